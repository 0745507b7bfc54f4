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

Latency: 2 clocks (one function), ``1 + n`` clocks for ``n`` stage functions.
Throughput: one pixel per clock.

*Stages*: ``function`` may be a list ``[f1, f2, ..., fn]``: ``f1`` gets the
input (and the position), each later one the registered result of the one
before it, and ``fn``'s result is the output.  Every intermediate result (a
value, a list or a dict of values) is registered, with the same clock enable
as the output register, so the combinational path of the block is the longest
of the ``fi``, not their sum: pipelining that changes the latency and nothing
else.

With ``position=True`` the block counts columns and rows (from ``sof`` and
``eol``) and gives ``function`` a :class:`Position` with ``x``, ``y`` and the
frame's ``width``/``height`` sampled with its first pixel.
"""

from dataclasses import dataclass

from amaranth.hdl import Cat, Module, Mux, Signal, Value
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
    function : callable or list of callables
        ``function(data)`` (or ``function(data, pos)``) returning a value, or a
        dict ``{field: value}`` for a struct ``out_shape``, or a list for an
        array ``out_shape``; evaluated combinationally on the input register.
        A list: pipeline stages (see above); the first gets ``data`` (and
        ``pos``), the others the previous stage's registered result in the
        form it was returned (value, list or dict).
    position : bool
        Track the pixel position (adds ``width``/``height`` inputs).
    max_width, max_height : int
        Bounds of the position counters (with ``position=True``).

    Attributes
    ----------
    latency : int
        Clocks from input to output: 2 for one function, ``1 + n`` for ``n`` stages.

    Members
    -------
    i : In(pixel_signature(in_shape))
    o : Out(pixel_signature(out_shape))
    width, height : In(range(max + 1)), only with ``position=True``.
    """

    def __init__(self, in_shape, out_shape, function, position=False,
                 max_width=4096, max_height=4096):
        stages = list(function) if isinstance(function, (list, tuple)) else [function]
        if not stages or not all(callable(f) for f in stages):
            raise TypeError(f"function must be callable or a non-empty list of callables, "
                            f"not {function!r}")
        self._in_shape, self._out_shape = in_shape, out_shape
        self._stages = stages
        self.latency = 1 + len(stages)
        self._position = position
        self.max_width, self.max_height = max_width, max_height
        members = {"i": In(pixel_signature(in_shape)), "o": Out(pixel_signature(out_shape))}
        if position:
            members["width"] = In(range(max_width + 1))
            members["height"] = In(range(max_height + 1))
        super().__init__(members)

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
            result = self._stages[0](p.data, pos)
        else:
            result = self._stages[0](p.data)
        valid, sof, eol = skid.o.valid, p.sof, p.eol
        for k, stage in enumerate(self._stages[1:]):
            result = _register(m, ce, result, f"s{k + 1}")
            regs = Signal(3, name=f"s{k + 1}_flags")
            with m.If(ce):
                m.d.sync += regs.eq(Cat(valid, sof, eol))
            valid, sof, eol = regs[0], regs[1], regs[2]
            result = stage(result)
        out = self.o.payload.data
        with m.If(ce):
            m.d.sync += [self.o.valid.eq(valid),
                         self.o.payload.sof.eq(sof), self.o.payload.eol.eq(eol)]
            if isinstance(result, dict):
                for k, v in result.items():
                    m.d.sync += out[k].eq(v)
            elif isinstance(result, (list, tuple)):
                for k, v in enumerate(result):
                    m.d.sync += out[k].eq(v)
            else:
                m.d.sync += out.eq(result)
        return m


def _register(m, ce, result, name):
    """``result`` (a value, a list or a dict of values) through registers enabled by ``ce``."""
    if isinstance(result, dict):
        return {k: _register(m, ce, v, f"{name}_{k}") for k, v in result.items()}
    if isinstance(result, (list, tuple)):
        return [_register(m, ce, v, f"{name}_{k}") for k, v in enumerate(result)]
    value = Value.cast(result)
    reg = Signal(value.shape(), name=name)
    with m.If(ce):
        m.d.sync += reg.eq(value)
    return reg
