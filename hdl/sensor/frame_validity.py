"""Invalidate output frames whose temporal window holds a bad or missing frame.

The sensor's outputs (flow, obstacle mask) each depend on a window of input
frames: output frame ``n`` on input frames ``n - window + 1 .. n``.  This block
sits on an output stream whose payload ``data`` has a ``valid`` field, counts
the output frames (by ``sof``) in step with the input guard's numbering
(:class:`~ridgeflow.hdl.sensor.frame_guard.FrameGuard`: the first frame after reset is number
1), and clears ``valid`` (and a ``confidence`` field with it) on every pixel of an
output frame when

- the window reaches before the first frame after reset (start-up), or
- the guard has marked any frame of the window bad (``bad_frames``), which
  it does as soon as the damage is seen; the current input frame's damage
  may come while its output frame is already streaming, and pixels sent
  before that point were computed from undamaged rows.

Latency: 2 clocks.  Throughput: one pixel per clock.
"""

from amaranth.hdl import Cat, Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.sensor.frame_guard import FRAME_NUMBERS
from ridgeflow.hdl.stream.pixel import pixel_layout, pixel_signature
from ridgeflow.hdl.stream.skid_buffer import SkidBuffer

__all__ = ["FrameValidity"]


class FrameValidity(wiring.Component):
    """Clear ``valid`` on output frames whose window is not whole (and
    ``confidence`` with it, where the shape has that field).

    Parameters
    ----------
    shape : StructLayout with a 1-bit ``valid`` field (and optionally ``confidence``)
    window : int
        Input frames per output frame, 1 .. FRAME_NUMBERS - 2.

    Members
    -------
    i, o : pixel streams of ``shape``
    bad_frames : In(FRAME_NUMBERS)
        From the guard.
    """

    def __init__(self, shape, window):
        if not 1 <= window <= FRAME_NUMBERS - 2:
            raise ValueError(f"window must be in [1, {FRAME_NUMBERS - 2}], not {window!r}")
        self._shape, self.window = shape, window
        super().__init__({
            "i": In(pixel_signature(shape)),
            "o": Out(pixel_signature(shape)),
            "bad_frames": In(FRAME_NUMBERS),
        })

    def elaborate(self, platform):
        m = Module()
        m.submodules.skid = skid = SkidBuffer(pixel_layout(self._shape))
        wiring.connect(m, wiring.flipped(self.i), skid.i)
        ce = Signal()
        m.d.comb += [ce.eq(~self.o.valid | self.o.ready), skid.o.ready.eq(ce)]
        p = skid.o.payload
        number = Signal(range(FRAME_NUMBERS))        # of the frame being output
        seen = Signal(range(self.window + 1))        # frames since reset, saturating
        cur = Mux(p.sof, (number + 1) % FRAME_NUMBERS, number)
        seen_now = Mux(p.sof & (seen < self.window), seen + 1, seen)
        with m.If(ce & skid.o.valid & p.sof):
            m.d.sync += [number.eq(cur), seen.eq(seen_now)]
        # Window bits: numbers cur - window + 1 .. cur, rotated out of the ring.
        doubled = Cat(self.bad_frames, self.bad_frames)
        span = Signal(self.window)
        m.d.comb += span.eq(doubled.bit_select(cur + (FRAME_NUMBERS - self.window + 1),
                                               self.window))
        ok = (seen_now >= self.window) & (span == 0)
        with m.If(ce):
            m.d.sync += [self.o.valid.eq(skid.o.valid), self.o.payload.eq(p),
                         self.o.payload.data.valid.eq(p.data.valid & ok)]
            if "confidence" in self._shape.members:     # 0 where not valid, as valid
                m.d.sync += self.o.payload.data.confidence.eq(
                    Mux(ok, p.data.confidence, 0))
        return m
