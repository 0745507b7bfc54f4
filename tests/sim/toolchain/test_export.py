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
