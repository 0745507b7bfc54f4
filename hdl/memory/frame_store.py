"""Frame stores: the previous frames of a pixel stream, read in lockstep.

Interface (every implementation): input stream ``i`` of the current frame's
pixels; output stream ``o`` whose ``data`` is an array of ``depth + 1``
values for the same pixel position: ``data[0]`` from ``depth`` frames ago
(oldest) ... ``data[depth - 1]`` from the previous frame, ``data[depth]`` the
current pixel.  The current frame is written as it passes.  Positions not
yet written (the first ``depth`` frames after reset) read as 0; consumers
discard their outputs by frame count.  ``width``/``height`` are the run-time
frame size (only the address counter uses them, through ``sof``).

:class:`OnChipFrameStore` keeps the frames in one block-RAM memory of
``max_width * max_height`` words of ``depth`` values (a per-pixel delay line:
read the word, shift the current pixel in, write it back), for small frames.
An external-memory implementation (AXI4) replaces it behind the same
interface.  In the Python simulation a numpy model may drive ``o`` instead.

Latency: 3 clocks (skid buffer, memory read, output register).  Throughput:
one pixel per clock.  Memory: ``max_width * max_height * depth * bits``.
"""

from amaranth.hdl import Cat, Module, Mux, Shape, Signal, unsigned
from amaranth.lib import data, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.stream.pixel import pixel_layout, pixel_signature
from ridgeflow.hdl.stream.skid_buffer import SkidBuffer

__all__ = ["OnChipFrameStore", "stored_layout"]


def stored_layout(shape, depth):
    return data.ArrayLayout(shape, depth + 1)


class OnChipFrameStore(wiring.Component):
    """``depth`` previous frames of ``shape`` pixels in on-chip memory.

    Parameters
    ----------
    shape : shape-like
    depth : int
        Stored frames, >= 1.
    max_width, max_height : int

    Members
    -------
    i : In(pixel_signature(shape))
    o : Out(pixel_signature(stored_layout(shape, depth)))
    width, height : In(range(max + 1))
    """

    def __init__(self, shape, depth, max_width, max_height):
        if not isinstance(depth, int) or depth < 1:
            raise ValueError(f"depth must be a positive integer, not {depth!r}")
        for name, v in (("max_width", max_width), ("max_height", max_height)):
            if not isinstance(v, int) or not 1 <= v <= 4096:
                raise ValueError(f"{name} must be an integer in [1, 4096], not {v!r}")
        self._shape, self.depth = shape, depth
        self.max_width, self.max_height = max_width, max_height
        super().__init__({
            "i": In(pixel_signature(shape)),
            "o": Out(pixel_signature(stored_layout(shape, depth))),
            "width": In(range(max_width + 1)),
            "height": In(range(max_height + 1)),
        })

    latency = 3

    def elaborate(self, platform):
        m = Module()
        bits = Shape.cast(self._shape).width
        words = self.max_width * self.max_height
        m.submodules.mem = mem = Memory(shape=unsigned(bits * self.depth), depth=words, init=[])
        rd = mem.read_port(transparent_for=())
        wr = mem.write_port()

        m.submodules.skid = skid = SkidBuffer(pixel_layout(self._shape))
        wiring.connect(m, wiring.flipped(self.i), skid.i)
        ce = Signal()
        m.d.comb += [ce.eq(~self.o.valid | self.o.ready), skid.o.ready.eq(ce)]
        p = skid.o.payload

        next_addr = Signal(range(words))
        addr = Mux(p.sof, 0, next_addr)
        with m.If(ce & skid.o.valid):
            m.d.sync += next_addr.eq(Mux(addr == words - 1, 0, addr + 1))
        m.d.comb += [rd.addr.eq(addr), rd.en.eq(ce)]

        # Stage 1: the memory word arrives; write the shifted word back.
        v1 = Signal()
        cur1 = Signal(bits)
        addr1 = Signal.like(next_addr)
        sof1, eol1 = Signal(), Signal()
        with m.If(ce):
            m.d.sync += [v1.eq(skid.o.valid), cur1.eq(p.data.as_value() if hasattr(p.data, "as_value") else p.data),
                         addr1.eq(addr), sof1.eq(p.sof), eol1.eq(p.eol)]
        old = rd.data
        if self.depth > 1:
            shifted = Cat(old[bits:], cur1)
        else:
            shifted = cur1
        m.d.comb += [wr.addr.eq(addr1), wr.data.eq(shifted), wr.en.eq(ce & v1)]
        with m.If(ce):
            m.d.sync += [self.o.valid.eq(v1),
                         self.o.payload.data.as_value().eq(Cat(old, cur1)),
                         self.o.payload.sof.eq(sof1), self.o.payload.eol.eq(eol1)]
        return m
