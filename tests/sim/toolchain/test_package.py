"""`ridgeflow package`: the IP directory parses back as the design, and FuseSoC runs its
lint and sim targets from a local library.

One small core (32x24, 128-bit AXI4, obstacle pipeline, aclk / aresetn) is packaged once
per module; the component's ports are compared with the Verilog module's own port
declarations, its interfaces with the top's, its registers with the SystemRDL source.
The default package (640x480, its bench the same IP at 32x24) is made once too: FuseSoC
runs its lint and sim targets (Icarus: about a minute of CPU for the bench's 11 frames).
"""

import contextlib
import io
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ridgeflow.golden.obstacle.scene import default_camera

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


@pytest.fixture(scope="module")
def default_package(tmp_path_factory):
    """``ridgeflow package --out DIR`` with every default: (directory, its stdout)."""
    from ridgeflow.sim.cli.main import main
    out = tmp_path_factory.mktemp("ip_default")
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        assert main(["package", "--out", str(out)]) == 0
    return out, text.getvalue()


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
    top = SensorTop("paper", W, H, "external", DW, default_camera(W, H), reset="aresetn")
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
    top = SensorTop("paper", W, H, "external", DW, default_camera(W, H), reset="aresetn")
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
def test_fusesoc_lint_and_sim_of_the_default_package(default_package, tmp_path):
    """What a user gets without options: lint of the 640x480 core, and the small bench
    (11 frames of 32x24 on the IP generated at that size) passing in Icarus."""
    packaged, _ = default_package
    lib = _fusesoc(tmp_path, "library", "add", "ridgeflow", str(packaged))
    assert lib.returncode == 0, lib.stdout + lib.stderr
    lint = _fusesoc(tmp_path, "run", "--target", "lint", VLNV)
    assert lint.returncode == 0, lint.stdout[-3000:] + lint.stderr[-3000:]
    t0 = time.perf_counter()
    sim = _fusesoc(tmp_path, "run", "--target", "sim", VLNV)
    seconds = time.perf_counter() - t0
    out = sim.stdout + sim.stderr
    assert sim.returncode == 0, out[-4000:]
    m = re.search(r"PASS: (\d+) frames of 32x24, (\d+) flow words and (\d+) mask words "
                  r"bit-exact", out)
    assert m, out[-4000:]
    assert int(m.group(1)) == 11
    assert int(m.group(2)) == int(m.group(3)) == int(m.group(1)) * 32 * 24
    print(out[out.index("PASS"):].splitlines()[0], f"({seconds:.0f} s)")


def test_the_default_package_is_small_and_says_what_to_do(default_package):
    from ridgeflow.sim.toolchain.designs import bench_camera
    packaged, stdout = default_package
    tb = packaged / "tb"
    assert sorted(p.name for p in tb.iterdir()) == [
        "flow.hex", "mask.hex", "ridgeflow_sensor_32x24.v", "ridgeflow_sensor_tb.v",
        "video.hex"]
    assert len((tb / "video.hex").read_text().splitlines()) == 11 * 32 * 24
    bench = (tb / "ridgeflow_sensor_tb.v").read_text()
    assert "ridgeflow_sensor_32x24 dut (" in bench
    assert "localparam W = 32, H = 24, FRAMES = 11," in bench
    # The bench's IP: the core's ports, generated at 32x24 with the camera scaled.
    small = (tb / "ridgeflow_sensor_32x24.v").read_text()
    big = (packaged / "ridgeflow_sensor.v").read_text()
    assert verilog_ports(small, "ridgeflow_sensor_32x24") == verilog_ports(big, "ridgeflow_sensor")
    cam = bench_camera(default_camera(640, 480), 640, 480, 32, 24)
    want = default_camera(32, 24)
    for k in ("focal_px", "cx", "cy", "height_m", "pitch_deg"):
        assert getattr(cam, k) == pytest.approx(getattr(want, k), abs=1e-9), k
    # Names are disjoint: both files can be compiled together.
    mods = lambda text: set(re.findall(r"^module (\S+)", text, re.M))  # noqa: E731
    assert not mods(small) & mods(big)
    total = sum(f.stat().st_size for f in packaged.rglob("*") if f.is_file())
    assert total < 20_000_000
    assert f"{total:,} bytes in {packaged}" in stdout
    lines = stdout.splitlines()
    steps = lines[lines.index("next steps:") + 1:]
    assert steps[0].startswith(f"  Vivado: Add Sources > {packaged}/ridgeflow_sensor.v; in a "
                               f"block design, right-click > Add Module > ridgeflow_sensor")
    assert "m_axi needs a segment of 6,144,000 bytes" in steps[1]
    assert f"{packaged}/sw/ridgeflow_regs.h" in steps[2]
    assert f"{packaged}/sw/registers.rdl" in steps[2]
    assert steps[-1].endswith("fusesoc run --target sim ridgeflow:ip:ridgeflow_sensor:0.1.0 "
                              "(the bench: 11 frames of 32x24)")


def test_the_core_file_describes_itself(default_package, packaged):
    yaml = pytest.importorskip("yaml")
    for directory, sim_sets in ((default_package[0], ["bench_rtl", "tb", "vectors"]),
                                (packaged, ["rtl", "tb", "vectors"])):
        text = (directory / "ridgeflow_sensor.core").read_text()
        core = yaml.safe_load(text)
        assert core["description"].startswith("ridgeflow optical-flow sensor (paper, up to ")
        assert set(core["targets"]) == {"default", "lint", "sim", "synth"}
        for name, target in core["targets"].items():
            assert len(target["description"]) > 20, name
        assert core["targets"]["sim"]["filesets"] == sim_sets
        assert "11 frames of 32x24" in core["targets"]["sim"]["description"]
        # CAPI2 filesets take no description: a comment above each says what it is.
        for name in core["filesets"]:
            assert re.search(rf"\n  # [^\n]+\n(  #[^\n]*\n)*  {name}:\n", text), name


def test_the_systemrdl_source_is_beside_the_header(packaged):
    """sw/registers.rdl is the register map's source, its parameters' defaults the core's
    maxima: PeakRDL-cheader on it writes the packaged header."""
    from peakrdl_cheader.exporter import CHeaderExporter
    from systemrdl import RDLCompiler
    from ridgeflow.hdl.sensor.register_map import RDL_PATH
    rdl = (packaged / "sw" / "registers.rdl").read_text()
    assert rdl != RDL_PATH.read_text() and "MAX_WIDTH = 32" in rdl and "MAX_HEIGHT = 24" in rdl
    rdlc = RDLCompiler()
    rdlc.compile_file(str(packaged / "sw" / "registers.rdl"))
    root = rdlc.elaborate("ridgeflow_sensor", "ridgeflow")
    header = packaged / "sw" / "ridgeflow_regs.h"
    again = packaged.parent / "again" / header.name
    again.parent.mkdir(exist_ok=True)
    CHeaderExporter().export(root.top, str(again), reuse_typedefs=False)
    assert again.read_text() == header.read_text()
    comp = (packaged / "component.xml").read_text()
    assert "<ipxact:name>sw/registers.rdl</ipxact:name>" in comp


def test_full_and_sized_benches(tmp_path):
    """--testbench full: the bench simulates the packaged core at its size;
    --testbench-size: the IP generated at that size."""
    from ridgeflow.sim.cli.main import main
    full = tmp_path / "full"
    assert main(["package", "--out", str(full), "--width", "40", "--height", "30",
                 "--data-width", "64", "--testbench", "full", "--tb-frames", "2"]) == 0
    assert not (full / "tb" / "ridgeflow_sensor_40x30.v").exists()
    bench = (full / "tb" / "ridgeflow_sensor_tb.v").read_text()
    assert "ridgeflow_sensor dut (" in bench and "localparam W = 40, H = 30, FRAMES = 2," in bench
    sized = tmp_path / "sized"
    assert main(["package", "--out", str(sized), "--width", "40", "--height", "30",
                 "--data-width", "64", "--testbench-size", "28x20", "--tb-frames", "2"]) == 0
    bench = (sized / "tb" / "ridgeflow_sensor_tb.v").read_text()
    assert "ridgeflow_sensor_28x20 dut (" in bench and "localparam W = 28, H = 20," in bench


@pytest.mark.parametrize("argv, message", [
    (["--tb-frames", "-1"], "--tb-frames must be 0 or more, not -1"),
    (["--testbench", "full", "--testbench-size", "32x24"],
     "--testbench full and --testbench-size exclude each other"),
    (["--testbench-size", "700x24"], "--testbench-size 700x24 must fit the core's 640x480"),
    (["--testbench-size", "16x12"],
     "--testbench-size 16x12 is narrower than the flow pipeline's minimum width 27"),
])
def test_bad_options_are_one_error_line(tmp_path, capsys, argv, message):
    from ridgeflow.sim.cli.main import main
    assert main(["package", "--out", str(tmp_path), *argv]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == f"ridgeflow: error: {message}"
