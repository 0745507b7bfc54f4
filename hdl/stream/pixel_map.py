"""A one-stage, per-pixel function on a pixel stream.

``PixelMap(in_shape, out_shape, function)`` registers ``function(data)`` (or
``function(data, pos)`` with ``position=True``) for each pixel and passes
``sof``/``eol`` along.  It is the glue between the windows and filters: the
arithmetic that combines window taps, products, roundings and saturations.

Pipeline: an input :class:`~ridgeflow.hdl.stream.skid_buffer.SkidBuffer` (so ``i.ready`` is a
register and the operands of ``function`` come from registers) and the output
register, with the clock enable ``ce = ~o.valid | o.ready``.  A multiply in
``function`` therefore has registered operands and a registered product, which
Yosys maps to a DSP48 / MULT18X18 block.

Latency: 2 clocks.  Throughput: one pixel per clock.

With ``position=True`` the block counts columns and rows (from ``sof`` and
``eol``) and gives ``function`` a :class:`Position` with ``x``, ``y`` and the
frame's ``width``/``height`` sampled with its first pixel.
"""

from dataclasses import dataclass

from amaranth.hdl import Module, Mux, Signal, Value
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.stream.pixel import pixel_layout, pixel_signature
from ridgeflow.hdl.stream.skid_buffer import SkidBuffer

__all__ = ["PixelMap", "Position"]


@dataclass
class Position:
    x: Value
    y: Value
    width: Value
    height: Value


class PixelMap(wiring.Component):
    """Registered per-pixel ``function`` from ``in_shape`` data to ``out_shape`` data.

    Parameters
    ----------
    in_shape, out_shape : shape-like
        Pixel data shapes.
    function : callable
        ``function(data)`` (or ``function(data, pos)``) returning a value, or a
        dict ``{field: value}`` for a struct ``out_shape``, or a list for an
        array ``out_shape``; evaluated combinationally on the input register.
    position : bool
        Track the pixel position (adds ``width``/``height`` inputs).
    max_width, max_height : int
        Bounds of the position counters (with ``position=True``).

    Members
    -------
    i : In(pixel_signature(in_shape))
    o : Out(pixel_signature(out_shape))
    width, height : In(range(max + 1)), only with ``position=True``.
    """

    def __init__(self, in_shape, out_shape, function, position=False,
                 max_width=4096, max_height=4096):
        if not callable(function):
            raise TypeError(f"function must be callable, not {function!r}")
        self._in_shape, self._out_shape = in_shape, out_shape
        self._function = function
        self._position = position
        self.max_width, self.max_height = max_width, max_height
        members = {"i": In(pixel_signature(in_shape)), "o": Out(pixel_signature(out_shape))}
        if position:
            members["width"] = In(range(max_width + 1))
            members["height"] = In(range(max_height + 1))
        super().__init__(members)

    latency = 2

    def elaborate(self, platform):
        m = Module()
        m.submodules.skid = skid = SkidBuffer(pixel_layout(self._in_shape))
        wiring.connect(m, wiring.flipped(self.i), skid.i)
        ce = Signal()
        m.d.comb += [ce.eq(~self.o.valid | self.o.ready), skid.o.ready.eq(ce)]
        p = skid.o.payload
        if self._position:
            nx = Signal(range(self.max_width + 1))
            ny = Signal(range(self.max_height + 1))
            fw = Signal.like(self.width)
            fh = Signal.like(self.height)
            x = Mux(p.sof, 0, nx)
            y = Mux(p.sof, 0, ny)
            with m.If(ce & skid.o.valid):
                m.d.sync += [nx.eq(Mux(p.eol, 0, x + 1)), ny.eq(Mux(p.eol, y + 1, y))]
                with m.If(p.sof):
                    m.d.sync += [fw.eq(self.width), fh.eq(self.height)]
            pos = Position(x, y, Mux(p.sof, self.width, fw), Mux(p.sof, self.height, fh))
            result = self._function(p.data, pos)
        else:
            result = self._function(p.data)
        out = self.o.payload.data
        with m.If(ce):
            m.d.sync += [self.o.valid.eq(skid.o.valid),
                         self.o.payload.sof.eq(p.sof), self.o.payload.eol.eq(p.eol)]
            if isinstance(result, dict):
                for k, v in result.items():
                    m.d.sync += out[k].eq(v)
            elif isinstance(result, (list, tuple)):
                for k, v in enumerate(result):
                    m.d.sync += out[k].eq(v)
            else:
                m.d.sync += out.eq(result)
        return m
