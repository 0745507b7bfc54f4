"""`ridgeflow package`: the IP directory parses back as the design, and FuseSoC runs its
lint and sim targets from a local library.

One small core (32x24, 128-bit AXI4, obstacle pipeline, aclk / aresetn) is packaged once
per module; the component's ports are compared with the Verilog module's own port
declarations, its interfaces with the top's, its registers with the SystemRDL source.
"""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("peakrdl_ipxact", reason="the ip extra (pip install -e \".[ip]\")")
pytest.importorskip("ipyxact", reason="the ip extra (pip install -e \".[ip]\")")

W, H, DW = 32, 24, 128
FUSESOC = Path(sys.executable).with_name("fusesoc")
VLNV = "ridgeflow:ip:ridgeflow_sensor:0.1.0"


@pytest.fixture(scope="module")
def packaged(tmp_path_factory):
    from ridgeflow.sim.cli.main import main
    out = tmp_path_factory.mktemp("ip")
    assert main(["package", "--out", str(out), "--width", str(W), "--height", str(H),
                 "--data-width", str(DW)]) == 0
    return out


def verilog_ports(text, module):
    """{port: (direction, width)} from the module's declarations in the Verilog text."""
    body = text[text.index(f"module {module}("):]
    body = body[:body.index("endmodule")]
    ports = {}
    for d, msb, name in re.findall(r"^\s*(input|output)\s+(?:\[(\d+):0\]\s+)?(\w+);", body,
                                   re.M):
        ports[name] = ("in" if d == "input" else "out", int(msb) + 1 if msb else 1)
    return ports


def test_the_component_parses_back_as_the_design(packaged):
    from ridgeflow.hdl.sensor.register_map import compile_register_map
    from ridgeflow.hdl.sensor.top import SensorTop
    from ridgeflow.sim.toolchain.ipxact import read_component
    comp = read_component(packaged / "component.xml")
    assert comp["vlnv"] == ("ridgeflow", "ip", "ridgeflow_sensor", "0.1.0")
    assert comp["module"] == "ridgeflow_sensor"
    vtext = (packaged / "ridgeflow_sensor.v").read_text()
    assert comp["ports"] == verilog_ports(vtext, "ridgeflow_sensor")
    assert comp["ports"]["aresetn"] == ("in", 1) and "rst" not in comp["ports"]
    top = SensorTop("paper", W, H, "external", DW, reset="aresetn")
    top._MustUse__silence = True
    want = {b.name: {"kind": b.kind, "mode": b.mode, "ports": b.ports,
                     "parameters": b.parameters} for b in top.interfaces()}
    assert comp["interfaces"] == want
    # Every port is in exactly one interface, and its Verilog carries the same name.
    mapped = [p for i in comp["interfaces"].values() for p in i["ports"]]
    assert sorted(mapped) == sorted(comp["ports"])
    for iface in comp["interfaces"].values():
        for phys, logical in iface["ports"].items():
            assert re.search(rf'X_INTERFACE_INFO = "xilinx.com:\w+:{iface["kind"]}:1.0 '
                             rf'\w+ {logical}" \*\)\n(\s*\(\* X_INTERFACE_PARAMETER = "[^"]*" \*\)\n)?'
                             rf'\s*(input|output)( \[\d+:0\])? {phys};',
                             vtext), phys
    # Only there: one X_INTERFACE_INFO per port, none on the submodules' ports.
    assert vtext.count("X_INTERFACE_INFO") == len(comp["ports"])
    assert vtext.count("X_INTERFACE_PARAMETER") == sum(bool(i["parameters"])
                                                       for i in comp["interfaces"].values())
    assert comp["interfaces"]["aresetn"]["parameters"] == {"POLARITY": "ACTIVE_LOW"}
    assert comp["interfaces"]["m_axis_flow"]["parameters"]["HAS_TKEEP"] == 1
    # Registers and fields: as the SystemRDL source says.
    rdl = {}
    for reg in compile_register_map(W, H).top.registers():
        rdl[reg.inst_name] = (reg.address_offset, {f.inst_name: (f.lsb, f.width)
                                                  for f in reg.fields()})
    assert {n: (r["offset"], {f: v[:2] for f, v in r["fields"].items()})
            for n, r in comp["registers"].items()} == rdl
    assert comp["registers"]["status"]["fields"]["short_line"][2] == "w1c"
    assert comp["registers"]["frame_size"]["fields"]["width"] == (0, 16, "rw", W)
    assert comp["parameters"] == {"CONFIG": "paper", "MAX_WIDTH": W, "MAX_HEIGHT": H,
                                  "DATA_WIDTH": DW, "FLOW_TDATA_WIDTH": 40,
                                  "MASK_TDATA_WIDTH": 8, "OBSTACLES": 1, "RESET": "aresetn"}
    for names in comp["files"].values():
        for name in names:
            assert (packaged / name).is_file(), name
    assert (packaged / "doc" / "registers" / "index.html").is_file()


def test_a_changed_component_is_caught(packaged, tmp_path):
    """The check fails when the file says something else than the design."""
    from ridgeflow.hdl.sensor.top import SensorTop
    from ridgeflow.sim.toolchain.package import check_component
    top = SensorTop("paper", W, H, "external", DW, reset="aresetn")
    top._MustUse__silence = True
    from ridgeflow.hdl.sensor.register_map import sensor_registers
    regs = sensor_registers(W, H)
    text = (packaged / "component.xml").read_text()
    assert check_component(packaged / "component.xml", top, regs) == []
    bad = tmp_path / "component.xml"
    bad.write_text(text.replace("<ipxact:name>long_line</ipxact:name>",
                                "<ipxact:name>lengthy_line</ipxact:name>"))
    assert any("register status" in d for d in check_component(bad, top, regs))
    bad.write_text(text.replace("<ipxact:logicalPort>\n                <ipxact:name>TKEEP",
                                "<ipxact:logicalPort>\n                <ipxact:name>TSTRB"))
    assert any("interface m_axis_flow" in d for d in check_component(bad, top, regs))


def _fusesoc(cwd, *args):
    return subprocess.run([str(FUSESOC), *args], cwd=cwd, capture_output=True, text=True,
                          timeout=1200)


needs_tools = pytest.mark.skipif(
    not FUSESOC.exists() or shutil.which("verilator") is None or shutil.which("iverilog") is None,
    reason="fusesoc (the ip extra), verilator and iverilog are needed")


@needs_tools
@pytest.mark.slow
def test_fusesoc_lint_and_sim_from_a_local_library(packaged, tmp_path):
    lib = _fusesoc(tmp_path, "library", "add", "ridgeflow", str(packaged))
    assert lib.returncode == 0, lib.stdout + lib.stderr
    lint = _fusesoc(tmp_path, "run", "--target", "lint", VLNV)
    assert lint.returncode == 0, lint.stdout[-3000:] + lint.stderr[-3000:]
    sim = _fusesoc(tmp_path, "run", "--target", "sim", VLNV)
    out = sim.stdout + sim.stderr
    assert sim.returncode == 0, out[-4000:]
    m = re.search(r"PASS: (\d+) frames of 32x24, (\d+) flow words and (\d+) mask words "
                  r"bit-exact", out)
    assert m, out[-4000:]
    assert int(m.group(2)) == int(m.group(3)) == int(m.group(1)) * W * H
    print(out[out.index("PASS"):].splitlines()[0])


def test_bad_options_are_one_error_line(tmp_path, capsys):
    from ridgeflow.sim.cli.main import main
    assert main(["package", "--out", str(tmp_path), "--tb-frames", "-1"]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == \
        "ridgeflow: error: --tb-frames must be 0 or more, not -1"
