"""The input guard: malformed video in, well-formed frames out, errors flagged.

Camera streams can break: a line too short or too long, a missing start of
frame, a frame that ends early.  Everything behind the guard (frame stores,
pipelines) relies on every frame having exactly ``width`` x ``height``
pixels, so the guard enforces it and records which frames were damaged:

- *missing start of frame*: pixels that arrive while a frame is expected
  but carry no ``sof`` are dropped; the next frame is marked bad (the
  temporal sequence has a gap).
- *short line* (``eol`` before column ``width - 1``): the rest of the row is
  padded with zeros; the frame is marked bad.
- *long line* (no ``eol`` at column ``width - 1``): the guard ends the row
  itself and drops the input up to and including its ``eol``; bad.
- *early end* (``sof`` before the frame is complete): the rest of the frame
  is padded, then the new frame starts with that ``sof`` pixel; bad.

The guard recovers at the next start of frame: the frame store and the
pipelines never lose their alignment.  ``frame_number`` (mod 32) counts the
frames the guard has started; ``bad_frames`` bit ``n`` tells whether frame
number ``n`` is bad (set as soon as the damage is seen, cleared when the
number is reused).  Output frames whose window contains a bad frame are
invalidated downstream (:class:`~ridgeflow.hdl.sensor.frame_validity.FrameValidity`).

Latency: 2 clocks (skid buffer, output register).  Throughput: one pixel per
clock; padding is generated at one pixel per clock without input.
"""

from amaranth.hdl import Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.stream.pixel import pixel_layout, pixel_signature
from ridgeflow.hdl.stream.skid_buffer import SkidBuffer

__all__ = ["FrameGuard", "FRAME_NUMBERS"]

FRAME_NUMBERS = 32


class FrameGuard(wiring.Component):
    """Enforce ``width`` x ``height`` frames on a pixel stream.

    Parameters
    ----------
    shape : shape-like
        Pixel data shape (8-bit grey for the sensor).
    max_width, max_height : int

    Members
    -------
    i : In(pixel_signature(shape))
        The camera stream, possibly malformed.
    o : Out(pixel_signature(shape))
        Well-formed frames.
    width, height : In(range(max + 1))
        Frame size, sampled with each frame's first pixel.
    frame_number : Out(range(32))
        Number of the frame being emitted (mod 32).
    bad_frames : Out(32)
        Bad flag of every frame number.
    short_line, long_line, missing_sof, early_end : Out(1)
        One-cycle pulses when that damage is seen (for sticky status bits).
    """

    def __init__(self, shape, max_width, max_height):
        self._shape = shape
        self.max_width, self.max_height = max_width, max_height
        super().__init__({
            "i": In(pixel_signature(shape)),
            "o": Out(pixel_signature(shape)),
            "width": In(range(max_width + 1)),
            "height": In(range(max_height + 1)),
            "frame_number": Out(range(FRAME_NUMBERS)),
            "bad_frames": Out(FRAME_NUMBERS),
            "short_line": Out(1),
            "long_line": Out(1),
            "missing_sof": Out(1),
            "early_end": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        m.submodules.skid = skid = SkidBuffer(pixel_layout(self._shape))
        wiring.connect(m, wiring.flipped(self.i), skid.i)
        p = skid.o.payload
        ce = Signal()
        m.d.comb += ce.eq(~self.o.valid | self.o.ready)

        # Where the next output pixel is in its frame, as registered flags (no compare
        # of a counter against the frame size between the registers and the outputs):
        # ``at_start``: it is a frame's first pixel (its size is sampled with it);
        # otherwise ``last_col_r`` / ``last_row_r`` tell whether it ends its row / is in
        # the frame's last row, and ``cols_left`` / ``rows_left`` count the pixels after
        # it in its row and the rows after its row.
        at_start = Signal(init=1)
        last_col_r = Signal()
        last_row_r = Signal()
        cols_left = Signal(range(self.max_width + 1))
        rows_left = Signal(range(self.max_height + 1))
        fw_m1 = Signal(range(self.max_width + 1))     # the frame's width - 1
        fw_is_1 = Signal()
        pending_bad = Signal()
        last_col = Mux(at_start, self.width == 1, last_col_r)
        last_row = Mux(at_start, self.height == 1, last_row_r)
        last_pix = last_col & last_row
        number = Mux(at_start, (self.frame_number + 1) % FRAME_NUMBERS, self.frame_number)

        emit = Signal()          # a pixel goes into the output register this cycle
        emit_data = Signal(self._shape)
        mark_bad = Signal()
        m.d.comb += [self.short_line.eq(0), self.long_line.eq(0), self.missing_sof.eq(0),
                     self.early_end.eq(0)]

        with m.If(ce):
            m.d.sync += self.o.valid.eq(emit)
        with m.If(emit):
            m.d.sync += [
                self.o.payload.data.eq(emit_data),
                self.o.payload.sof.eq(at_start),
                self.o.payload.eol.eq(last_col),
                at_start.eq(last_pix),
            ]
            with m.If(last_col):
                # The next row's first pixel (unless the frame ends here).
                m.d.sync += [
                    cols_left.eq(Mux(at_start, self.width - 1, fw_m1)),
                    last_col_r.eq(Mux(at_start, self.width == 1, fw_is_1)),
                    rows_left.eq(Mux(at_start, self.height - 2, rows_left - 1)),
                    last_row_r.eq(Mux(at_start, self.height == 2, rows_left == 1)),
                ]
            with m.Else():
                m.d.sync += [
                    cols_left.eq(Mux(at_start, self.width - 2, cols_left - 1)),
                    last_col_r.eq(Mux(at_start, self.width == 2, cols_left == 1)),
                ]
                with m.If(at_start):
                    m.d.sync += [rows_left.eq(self.height - 1),
                                 last_row_r.eq(self.height == 1)]
            with m.If(at_start):
                # A new frame: its size, its number, its bad flag (a gap before it).
                m.d.sync += [fw_m1.eq(self.width - 1), fw_is_1.eq(self.width == 1),
                             self.frame_number.eq(number), pending_bad.eq(0),
                             self.bad_frames.bit_select(number, 1).eq(pending_bad | mark_bad)]
        with m.If(mark_bad & ~(emit & at_start)):
            m.d.sync += self.bad_frames.bit_select(number, 1).eq(1)

        def take_pixel():
            """Emit the input pixel and find what is wrong with its row."""
            m.d.comb += [skid.o.ready.eq(ce), emit.eq(ce), emit_data.eq(p.data)]
            with m.If(ce):
                with m.If(p.eol & ~last_col):
                    m.d.comb += [mark_bad.eq(1), self.short_line.eq(1)]
                    m.next = "PAD_ROW"
                with m.Elif(~p.eol & last_col):
                    m.d.comb += [mark_bad.eq(1), self.long_line.eq(1)]
                    m.next = "DROP"

        with m.FSM():
            with m.State("FRAME"):
                with m.If(skid.o.valid & at_start):
                    with m.If(p.sof):
                        take_pixel()
                    with m.Else():
                        # Missing start of frame: drop; the next frame is bad.
                        m.d.comb += [skid.o.ready.eq(1), self.missing_sof.eq(~pending_bad)]
                        m.d.sync += pending_bad.eq(1)
                with m.Elif(skid.o.valid & p.sof):
                    # Early end: pad the rest of the frame, keep the sof pixel.
                    m.d.comb += [mark_bad.eq(1), self.early_end.eq(1)]
                    m.next = "PAD_FRAME"
                with m.Elif(skid.o.valid):
                    take_pixel()
            with m.State("PAD_ROW"):
                m.d.comb += [emit.eq(ce), emit_data.eq(0)]
                with m.If(ce & last_col):
                    m.next = "FRAME"
            with m.State("PAD_FRAME"):
                m.d.comb += [emit.eq(ce), emit_data.eq(0)]
                with m.If(ce & last_pix):
                    m.next = "FRAME"
            with m.State("DROP"):
                # The rest of a long line is dropped; a sof ends the frame early.
                with m.If(skid.o.valid & p.sof):
                    with m.If(at_start):
                        m.next = "FRAME"
                    with m.Else():
                        m.d.comb += [mark_bad.eq(1), self.early_end.eq(1)]
                        m.next = "PAD_FRAME"
                with m.Elif(skid.o.valid):
                    m.d.comb += skid.o.ready.eq(1)
                    with m.If(p.eol):
                        m.next = "FRAME"
        return m

