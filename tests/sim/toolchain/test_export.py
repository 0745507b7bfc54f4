"""The stream blocks convert to Verilog (builtin Yosys) as top-level designs that the
simulators accept, with the ports and the block RAMs of the design."""

import re
import shutil

import pytest
from amaranth.back import verilog
from amaranth.hdl import signed
from amaranth.lib import data

from ridgeflow.hdl.stream.fir import FIR1D
from ridgeflow.sim.toolchain.export import iverilog_compile, lint
from ridgeflow.sim.harness.verilator_backend import verilog_ports

LAYOUT = data.StructLayout({"x": signed(8), "y": signed(8)})


@pytest.fixture(scope="module")
def fir_verilog(tmp_path_factory):
    """A design holding skid buffers, line buffers, a vertical window and the FIR's sum."""
    text = verilog.convert(FIR1D([1, 2, 1], LAYOUT, 2, 8, "y", max_width=32, max_height=16),
                           name="fir_y")
    path = tmp_path_factory.mktemp("export") / "fir_y.v"
    path.write_text(text)
    return text, path


def test_fir_ports(fir_verilog):
    text, _ = fir_verilog
    ports = verilog_ports(text, "fir_y")
    assert ports["clk"] == ("input", 1) and ports["rst"] == ("input", 1)
    for stream, d in (("i", "input"), ("o", "output")):
        assert ports[f"{stream}__valid"][0] == d
        assert ports[f"{stream}__ready"][0] == ("output" if d == "input" else "input")
    # two 8-bit channels and the sof / eol flags in, one channel more for o
    assert ports["i__payload"][1] >= 2 * 8 + 2


def test_fir_keeps_its_line_buffers(fir_verilog):
    """The vertical window's rows are memories: one line of at most 32 pixels each."""
    text, _ = fir_verilog
    memories = re.findall(r"^\s*reg \[(\d+):0\] \S+ \[(\d+):0\];", text, re.M)
    assert memories, "no memory in the exported Verilog"
    assert any(int(depth) + 1 == 32 for _, depth in memories)


@pytest.mark.skipif(shutil.which("iverilog") is None, reason="iverilog is not installed")
def test_fir_compiles_with_icarus(fir_verilog):
    iverilog_compile(fir_verilog[1])


@pytest.mark.skipif(shutil.which("verilator") is None, reason="verilator is not installed")
def test_fir_lints_clean(fir_verilog):
    assert lint(fir_verilog[1], "fir_y").strip() == ""


def test_port_attributes_go_on_the_top_modules_port_declarations():
    from ridgeflow.sim.toolchain.export_sensor import with_port_attributes
    text = ("module sub(a, q);\n  input a;\n  output q;\nendmodule\n"
            "module top(a, b, q);\n  input a;\n  wire a;\n  input [3:0] b;\n"
            "  output q;\nendmodule\n")
    out = with_port_attributes(text, "top", {"a": {"X": "1"}, "b": {"X": "2", "Y": "3 4"}})
    assert out == ("module sub(a, q);\n  input a;\n  output q;\nendmodule\n"
                   "module top(a, b, q);\n  (* X = \"1\" *)\n  input a;\n  wire a;\n"
                   "  (* X = \"2\" *)\n  (* Y = \"3 4\" *)\n  input [3:0] b;\n"
                   "  output q;\nendmodule\n")
    with pytest.raises(RuntimeError, match="module top declares no port c, d"):
        with_port_attributes(text, "top", {"d": {}, "c": {}, "a": {}})
