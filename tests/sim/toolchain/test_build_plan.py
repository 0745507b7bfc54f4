"""ridgeflow build: ISE and Vivado plans for the sensor core."""

from ridgeflow.sim.cli.main import main


def test_ise_and_vivado_plans(tmp_path, capsys):
    ise = tmp_path / "ise"
    assert main(["build", "--device", "xc4vfx60", "--width", "32", "--height", "16",
                 "--data-width", "64", "--out", str(ise)]) == 0
    names = {p.name for p in ise.iterdir()}
    assert {"ridgeflow_sensor.v", "ridgeflow_sensor.xst", "ridgeflow_sensor.ucf",
            "ridgeflow_sensor.prj", "build_ridgeflow_sensor.sh"} <= names
    xst = (ise / "ridgeflow_sensor.xst").read_text()
    assert "-p xc4vfx60ff1152-10" in xst and "-iobuf NO" in xst
    assert 'PERIOD "clk" 10 ns' in (ise / "ridgeflow_sensor.ucf").read_text()
    assert "m_axi_araddr" in (ise / "ridgeflow_sensor.v").read_text()
    viv = tmp_path / "vivado"
    assert main(["build", "--device", "xc7a100t", "--width", "32", "--height", "16",
                 "--data-width", "64", "--clock-mhz", "150", "--out", str(viv)]) == 0
    tcl = (viv / "ridgeflow_sensor.tcl").read_text()
    assert "synth_design -top ridgeflow_sensor -mode out_of_context" in tcl
    assert "xc7a100t" in tcl
    assert "-period 6.66667 [get_ports clk]" in (viv / "ridgeflow_sensor.xdc").read_text()
    capsys.readouterr()
    assert main(["build", "--device", "xc9"]) == 2
    assert "unknown device 'xc9'" in capsys.readouterr().err
