"""ridgeflow build --board: board tops from amaranth-boards (plans only: a bitstream
takes minutes and is built by hand, see docs/timing.md)."""

import json

import pytest

from ridgeflow.sim.cli.main import main
from ridgeflow.sim.toolchain.boards import routed_fmax

pytest.importorskip("amaranth_boards")


def test_vivado_plan_arty(tmp_path, capsys):
    out = tmp_path / "arty"
    assert main(["build", "--board", "arty-a7-100t", "--width", "32", "--height", "16",
                 "--no-obstacles", "--out", str(out), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["flow"] == "vivado" and rep["bitstream"] is None
    assert rep["routed"] is None and rep["bitstream_bytes"] is None
    assert rep["device"] == "xc7a100ti" and rep["clock_hz"] == 100e6
    xdc = (out / "ridgeflow_board.xdc").read_text()
    assert "create_clock -name clk100_0__io -period 10.0" in xdc
    assert "LOC E3" in xdc and "LOC C2" in xdc and "LOC H5" in xdc   # clock, reset, LED 0
    tcl = (out / "ridgeflow_board.tcl").read_text()
    assert "xc7a100ticsg324-1L" in tcl and "synth_design -top ridgeflow_board" in tcl
    verilog = (out / "ridgeflow_board.v").read_text()
    assert "module ridgeflow_board" in verilog and "sensor" in verilog


def test_ecp5_plan_ulx3s(tmp_path, capsys):
    out = tmp_path / "ulx3s"
    assert main(["build", "--board", "ulx3s-85f", "--width", "32", "--height", "16",
                 "--no-obstacles", "--plan-only", "--out", str(out)]) == 0
    lpf = (out / "ridgeflow_board.lpf").read_text()
    assert 'SITE "G2"' in lpf and 'SITE "D6"' in lpf and 'SITE "B2"' in lpf  # clk25, PWR, LED 0
    assert "FREQUENCY" in lpf and "25000000" in lpf
    script = (out / "build_ridgeflow_board.sh").read_text()
    assert "--85k" in script and "ecppack" in script.lower()
    assert "rename -hide" in (out / "ridgeflow_board.ys").read_text()
    capsys.readouterr()


@pytest.mark.parametrize("argv, message", [
    (["--board", "de0"], "unknown board 'de0'"),
    (["--board", "ulx3s-85f", "--width", "1", "--plan-only"], "at least 2x2"),
])
def test_board_errors(argv, message, capsys):
    assert main(["build", *argv]) == 2
    assert message in capsys.readouterr().err


def test_board_or_device(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["build", "--board", "ulx3s-85f", "--device", "xc4vfx60"])
    assert exc.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err


def test_routed_fmax_is_the_last_report_of_the_log():
    log = ("Info: Max frequency for clock '$glbnet$clk': 44.99 MHz (PASS at 25.00 MHz)\n"
           "Info: Routing..\n"
           "Info: Max frequency for clock '$glbnet$clk': 21.50 MHz (FAIL at 25.00 MHz)\n")
    assert routed_fmax(log) == {"clock": "$glbnet$clk", "fmax_mhz": 21.5, "target_mhz": 25.0,
                                "meets_target": False}
    assert routed_fmax("Info: Program finished normally.\n") is None
