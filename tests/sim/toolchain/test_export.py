"""The stream blocks convert to Verilog (builtin Yosys) as top-level designs."""

from amaranth.back import verilog
from amaranth.hdl import signed
from amaranth.lib import data

from ridgeflow.hdl.stream.fir import FIR1D


def test_fir_converts():
    # One design holding every block: skid buffer, line buffers, vertical window, FIR.
    layout = data.StructLayout({"x": signed(8), "y": signed(8)})
    text = verilog.convert(FIR1D([1, 2, 1], layout, 2, 8, "y", max_width=32, max_height=16),
                           name="fir_y")
    assert "module fir_y" in text
    assert text.count("reg [") > 0


def test_port_attributes_go_on_the_top_modules_port_declarations():
    import pytest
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
