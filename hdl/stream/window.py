"""Sliding windows over pixel streams, with edge replication.

Both windows take a pixel stream (:func:`~ridgeflow.hdl.stream.pixel.pixel_layout`) and emit a
pixel stream of the same frame size whose ``data`` is an
:class:`~amaranth.lib.data.ArrayLayout` of ``taps`` values: the window centred
on the pixel, tap 0 the leftmost (:class:`HorizontalWindow`) or topmost
(:class:`VerticalWindow`) one.  With ``r = (taps - 1) // 2``, the window of
pixel ``(y, x)`` is, for ``i = 0 .. taps-1``::

    horizontal: frame[y, clamp(x - r + i, 0, width - 1)]
    vertical:   frame[clamp(y - r + i, 0, height - 1), x]

(edge replication); ``sof``/``eol`` are those of the centre pixel.  Every
frame size from 1 x 1 up to the elaboration limits is supported, including
frames narrower or shorter than the window.

Fixed-point format: none; the pixel data (any shape) is copied unchanged
into the taps.

Both blocks run at one pixel per clock with rows back to back (no horizontal
blanking needed), have a :class:`~ridgeflow.hdl.stream.skid_buffer.SkidBuffer` on their input
(so ``i.ready`` is a register) and use a global clock enable, ``ce = ~o.valid
| o.ready`` (``o.ready`` alone with ``lockstep``): the output sequence does
not depend on input gaps or output back-pressure.

:class:`VerticalWindow` registers its line buffer's word twice by default
(for routed timing on ECP5); inside :func:`vertical_window_read_latency`
``(1)`` every vertical window built takes one read register, which saves
``(taps - 1)`` pixel registers each and a clock of latency (a Virtex part, whose
block RAM is fast enough at 100 MHz: ``ridgeflow synth`` for ``xc2vp`` and
``xc4v``).  The output values are the same.
"""

import contextlib
import contextvars

from amaranth.hdl import Cat, Const, Module, Mux, Shape, Signal, Value
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.stream.line_buffer import LineBuffer, check_dimension
from ridgeflow.hdl.stream.pixel import pixel_layout, pixel_signature
from ridgeflow.hdl.stream.skid_buffer import SkidBuffer

__all__ = ["HorizontalWindow", "VerticalWindow", "MAX_TAPS", "vertical_window_read_latency",
           "default_read_latency"]

#: Largest window accepted.
MAX_TAPS = 63

_READ_LATENCY = contextvars.ContextVar("vertical_window_read_latency", default=2)


def _check_read_latency(latency):
    if isinstance(latency, bool) or latency not in (1, 2):
        raise ValueError(f"read_latency must be 1 or 2, not {latency!r}")


@contextlib.contextmanager
def vertical_window_read_latency(latency):
    """Within the block, :class:`VerticalWindow` (and
    :class:`~ridgeflow.hdl.stream.fir.FIR1D` along ``y``) built without an explicit
    ``read_latency`` read their line buffer with this latency, 1 or 2 (the default
    outside).  Elaboration builds most windows, so the design's export belongs
    inside the block too."""
    _check_read_latency(latency)
    token = _READ_LATENCY.set(latency)
    try:
        yield
    finally:
        _READ_LATENCY.reset(token)


def default_read_latency() -> int:
    """The line-buffer read latency a :class:`VerticalWindow` built now takes by default."""
    return _READ_LATENCY.get()


def _check_lockstep(lockstep):
    if not isinstance(lockstep, bool):
        raise TypeError(f"lockstep must be a bool, not {lockstep!r}")


def _check_window(shape, taps):
    try:
        Shape.cast(shape)
    except TypeError as e:
        raise TypeError(f"Pixel data shape must be a shape-like object, not {shape!r}") from e
    if not isinstance(taps, int) or isinstance(taps, bool):
        raise TypeError(f"Number of taps must be an integer, not {taps!r}")
    if taps < 1 or taps % 2 == 0 or taps > MAX_TAPS:
        raise ValueError(f"Number of taps must be odd and between 1 and {MAX_TAPS}, not {taps}")


class HorizontalWindow(wiring.Component):
    """Horizontal ``taps``-pixel window with edge replication.

    The window is a shift register that runs continuously across row ends, so
    a pixel's window is complete ``r`` pixels after it entered.  The output
    taps are registers, each loaded through one 2:1 multiplexer whose inputs
    and select are registers: a left tap takes its right neighbour's old value
    (the window of the next pixel of a row is the old one shifted by one) or,
    at a row start, the centre pixel; a right tap takes its shift-register
    entry, or the row's last pixel (kept in a register) where that entry
    belongs to the next row.  Row boundaries are found from the
    ``eol``/``sof`` flags, so the block needs no geometry inputs and accepts
    any row width ``>= 1`` (the minimum width is 1; ``max_width`` only
    documents and checks the limit of the pipeline it belongs to); every row
    must end with ``eol``, including a frame's last (:mod:`ridgeflow.hdl.stream.pixel`).  The
    data is copied unchanged.

    Latency (from a transfer on ``i`` to the transfer on ``o`` with
    ``o.ready`` high): a pixel at column ``x`` goes out 2 clocks after the
    input pixel at column ``min(x + r, width - 1)`` came in, i.e. ``r + 2``
    clocks at full rate; 1 clock of it is the input skid buffer.  The last ``r`` pixels of a row need no later input: whenever the
    input has a gap after an ``eol`` pixel, the block advances by itself and
    emits them, so a frame is completely out ``r + 2`` clocks after its last
    pixel went in, and the block never stalls its source (``i.ready`` is low
    only under output back-pressure).

    Throughput: one pixel per clock, sustained, rows back to back.

    Resources: ``taps - 1`` pixel registers, the output register (``taps``
    pixels), one more pixel register (the row's last pixel) and ``r + 1`` flag
    registers; ``2 * r`` 2:1 multiplexers of the pixel width for the taps and
    ``r - 1`` for the last pixel (about ``3 * r`` LUT4 per bit: 1,464 LUTs for
    six 18-bit channels and 11 taps, the tensor x pass of ``improved`` on
    Virtex-4; a multiplexer chain from tap to tap would take more); the input
    skid buffer (2 pixels).

    Parameters
    ----------
    shape : shape-like
        Shape of the pixel data (any shape, including a struct of channels).
    taps : int
        Window size, odd, ``1 <= taps <= 63``.
    max_width : int
        Largest row width, ``1 <= max_width <= 4096``.
    lockstep : bool
        Clock enable ``o.ready`` alone, not ``~o.valid | o.ready`` (default
        ``False``): for an owner that drives ``o.ready`` with its own clock
        enable and takes the window as its first pipeline stage (:class:`~ridgeflow.hdl.stream.fir.FIR1D`).
        The window then does not refill an empty output register while the owner
        stalls (the same output sequence, and one pixel per clock); the owner's
        stages, the window's and its skid buffer's enables are one logic level
        from the owner's enable instead of three (a path of the flow core's
        tensor pass on ECP5).

    Members
    -------
    i : ``In(pixel_signature(shape))``
        Input pixels.
    o : ``Out(pixel_signature(data.ArrayLayout(shape, taps)))``
        Windows; ``o.payload.data[i]`` is the pixel at column ``x - r + i``
        (clamped), ``sof``/``eol`` those of the centre pixel.
    """

    def __init__(self, shape, taps, max_width, *, lockstep=False):
        _check_window(shape, taps)
        check_dimension("max_width", max_width)
        _check_lockstep(lockstep)
        self._lockstep = lockstep
        self._shape = shape
        self._taps = taps
        self._max_width = max_width
        super().__init__({
            "i": In(pixel_signature(shape)),
            "o": Out(pixel_signature(data.ArrayLayout(shape, taps))),
        })

    shape = property(lambda self: self._shape)
    lockstep = property(lambda self: self._lockstep)
    taps = property(lambda self: self._taps)
    max_width = property(lambda self: self._max_width)

    #: Clocks from a transfer on ``i`` to a transfer on ``o``, not counting the ``r``-pixel lag.
    latency = 2

    def elaborate(self, platform):
        m = Module()
        K = self._taps
        r = (K - 1) // 2

        m.submodules.skid = skid = SkidBuffer(pixel_layout(self._shape))
        wiring.connect(m, wiring.flipped(self.i), skid.i)
        src = skid.o

        entry = data.StructLayout({"data": self._shape, "sof": 1, "eol": 1, "real": 1})
        # sr[0] is the newest entry; entries are pixels (real=1) or bubbles (real=0).
        sr = [Signal(entry, name=f"sr{k}") for k in range(K - 1)]

        ce = Signal()
        push = Signal()
        bubble = Signal()
        advance = Signal()
        m.d.comb += [
            ce.eq(self.o.ready if self._lockstep else ~self.o.valid | self.o.ready),
            src.ready.eq(ce),
            push.eq(ce & src.valid),
            advance.eq(push | bubble),
        ]
        if r > 0:
            # The r newest entries have not been the centre yet.  After the row's last
            # pixel, bubbles may push them out while the input is idle.
            pending = Signal()
            m.d.comb += [
                pending.eq(Cat(*[sr[k].real for k in range(r)]).any()),
                bubble.eq(ce & ~src.valid & pending & (~sr[0].real | sr[0].eol)),
            ]

        new = Signal(entry)
        m.d.comb += [
            new.data.eq(src.payload.data),
            new.sof.eq(src.payload.sof & push),
            new.eol.eq(src.payload.eol & push),
            new.real.eq(push),
        ]

        # The next state of the window: e[0] newest, e[r] the centre, e[K-1] the oldest.
        e = [new] + sr
        centre = e[r]

        # The output taps are registers that load on an advance, each through one 2:1
        # multiplexer whose inputs and select are registers (synthesis would otherwise
        # merge the select logic, or a chain of multiplexers from tap to tap, into wide
        # multiplexers for every bit):
        #  - left tap r - j: the new centre at a row start, else the old tap r - j + 1
        #    (within a row the window of the new centre is the old one shifted by one);
        #  - right tap r + j: e[r - j] if it is in the centre's row, else the row's last
        #    pixel, which is then at most j - 1 pixels ahead of the centre: `last`.
        # The selects and `last` of an advance are computed at the advance before, from
        # the entries that will then be sr (e[k] now is e[k + 1] then).  The newest tap's
        # select needs no term of the new input: a bubble follows an eol or a bubble, and
        # a pixel with sof follows an eol (or a bubble, or nothing since reset).
        out = self.o.payload.data
        if r > 0:
            row_start = Signal(init=1)          # the centre starts a row
            last = Signal(self._shape, name="row_last")
            blocked = [Signal(name=f"right_blocked{j}", init=1) for j in range(1, r + 1)]
            nearest = Value.cast(e[0].data)
            for k in range(1, r):
                nearest = Mux(e[k].eol, e[k].data, nearest)
            nxt = [Const(0)]
            for j in range(1, r + 1):           # right tap j at the next advance
                nxt.append(nxt[-1] | e[r - j].eol
                           | (~e[r - j - 1].real | e[r - j - 1].sof if j < r else 0))
            with m.If(advance):
                m.d.sync += [
                    row_start.eq(e[r - 1].sof | ~e[r].real | e[r].eol),
                    last.eq(nearest),
                ]
                m.d.sync += [blocked[j - 1].eq(nxt[j]) for j in range(1, r + 1)]

        with m.If(ce):
            m.d.sync += self.o.valid.eq(0)
            with m.If(advance):
                m.d.sync += [sr[k].eq(e[k]) for k in range(K - 1)]
                m.d.sync += [
                    self.o.valid.eq(centre.real),
                    self.o.payload.sof.eq(centre.sof),
                    self.o.payload.eol.eq(centre.eol),
                    out[r].eq(centre.data),
                ]
                for j in range(1, r + 1):
                    m.d.sync += [
                        out[r - j].eq(Mux(row_start, centre.data, out[r - j + 1])),
                        out[r + j].eq(Mux(blocked[j - 1], last, e[r - j].data)),
                    ]

        return m


class VerticalWindow(wiring.Component):
    """Vertical ``taps``-row window with edge replication, on one line buffer of ``taps - 1`` rows.

    One :class:`~ridgeflow.hdl.stream.line_buffer.LineBuffer` holds, for every column, the
    ``taps - 1`` rows above the newest one in one word; when row ``y + r``
    comes in, the window of row ``y`` is complete.  The word of a column is
    read when its pixel comes in, registered twice (``read_latency=2``, the
    default: the block RAM's output goes straight into a register, no logic
    between; once with ``read_latency=1``) and written back ``read_latency``
    clocks later, shifted by one row (the new pixel in, the
    oldest row out), at that column (``separate_w_addr``): all older rows of
    the column at once, with no pipeline skew to register.  Column ``x`` is
    read again ``width - 2`` clocks after that write, so the block runs
    frames of width 1 or 2 over 3 internal columns (below).  Bottom edge: in
    the flush rows the word's newest row is kept, so it holds the frame's
    last row, and the newest row is replaced by it; the older rows shift
    these copies on, so every row below the frame reads as its last row.  Top
    edge: in the frame's first row, the word's rows 1 .. ``r`` are written
    with its pixel too, so every row above the frame reads as its first row
    (``r`` 2:1 multiplexers on the write-back, select a registered flag).
    The output taps are the word's rows and the newest pixel as they are (the
    newest one through the bottom edge's 2:1 multiplexer): no multiplexer
    picks among the ``taps`` rows, and none sits between the block RAM and a
    register (on ECP5 the DP16KD's clock-to-out alone is 4.3 ns).
    No read whose word is used hits the column written on the same clock (3
    or more internal columns), so the line buffer is ``collision_free``: no
    read-before-write emulation behind the RAM.

    Geometry: the frame size comes from the ``width`` and ``height`` inputs
    (``1 <= width <= max_width``, ``1 <= height <= max_height``; the minimum
    frame is 1 x 1; values outside these bounds give undefined output).  They are captured together with every pixel on ``i``
    and the values that came with a frame's first pixel hold for the whole
    frame, including its flush, so a source may change them any time before
    it presents the next frame's first pixel.  The ``sof``/``eol`` flags of
    the output are generated from the geometry; those of the input are not
    used (a well-formed input has them where the geometry says).

    Latency (from a transfer on ``i`` to the transfer on ``o`` with
    ``o.ready`` high): output pixel ``(y, x)`` goes out :attr:`latency` = 4
    clocks (3 with ``read_latency=1``, 2 for ``taps = 1``) after input pixel
    ``(y + r, x)`` came in (1 of them in the input skid buffer, 2 or 1 the
    line buffer read, 1 the output register), i.e. ``r`` rows plus
    :attr:`latency` clocks at full rate, whatever ``taps`` (width >= 3).
    For the last ``r`` rows there is no input row ``y + r``: after the frame's
    last pixel, the block **flushes** by itself, stepping through ``r``
    phantom rows (``r * width`` clocks, starting 1 clock after the last pixel
    came in) with ``i.ready`` low once its 2-entry input skid buffer is full.
    The next frame's pixels wait meanwhile, so a source with at least ``r *
    width`` clocks (``r`` lines) of vertical blanking is never stalled.  A
    frame is completely out ``r * width + 4`` clocks after its last pixel
    came in.

    Throughput: one pixel per clock, sustained, rows back to back; between
    frames, ``r * width`` clocks of flush.  Frames of width 1 or 2 (``taps >
    1``) run at 1/3 or 2/3 rate: every row has pad columns up to column 2
    that take no input pixel (``i.ready`` low once the skid buffer is full),
    write nothing and give no output, so that the delayed write of a column
    comes before its next read; such a frame takes ``3 * height`` clocks plus
    a flush of ``3 * r``, and a pixel may wait some clocks more in the skid
    buffer than the latency above (behind a source at full rate: 1 at width 2,
    up to 4 at width 1).  The output values do not change.

    Resources: one line buffer of ``max_width`` words of ``taps - 1`` pixels
    (block RAM, see :class:`~ridgeflow.hdl.stream.line_buffer.LineBuffer`; one wide memory
    fills the block RAMs better than ``taps - 1`` narrow ones: up to 1024
    columns, about ``ceil((taps - 1) * bits / 18)`` RAMB16 instead of ``(taps
    - 1) * ceil(bits / 18)``, e.g. 14 instead of 18 for the 7-tap spatial
    window of ``improved``'s three 14-bit channels; its first read register
    is that of the RAM, its second ``taps - 1`` pixel registers where the
    RAM's output register is not used, e.g. on ECP5 and Virtex-4 with Yosys;
    none with ``read_latency=1``), ``taps + 2`` pixel registers (the output
    register of ``taps`` pixels and the newest row's pixel, which waits
    ``read_latency`` clocks for the line buffer outputs; ``taps + 1`` with
    ``read_latency=1``), ``read_latency``
    registers of the item's flags and column, ``r + 1`` 2:1 multiplexers of
    the pixel width, column/row counters and the input skid buffer (2 pixels
    with the geometry).  For six 18-bit channels and 11 taps, the tensor y
    pass of ``improved``, on Virtex-4 (``ridgeflow synth --stage ofc``), with
    a 1-clock line buffer read and the top edge's multiplexers on the
    output: 1,619 FFs and 1,141 LUTs with the skid buffer (260 FFs, 134
    LUTs), 60 RAMB16.  A chain of one pipeline stage per line buffer would
    carry ``taps * (taps - 1) / 2`` pixel registers of skew, and one
    ``taps``-to-1 row multiplexer per tap as many LUTs again: the window keeps
    its rows in one line-buffer word instead.

    Parameters
    ----------
    shape : shape-like
        Shape of the pixel data (any shape, including a struct of channels).
    taps : int
        Window size, odd, ``1 <= taps <= 63``.
    max_width : int
        Largest frame width (line buffer depth), ``1 <= max_width <= 4096``.
    max_height : int
        Largest frame height, ``1 <= max_height <= 4096``.
    lockstep : bool
        As :class:`HorizontalWindow`'s (default ``False``).
    read_latency : int or None
        Registers behind the line buffer's read, 1 or 2; ``None`` (default) takes
        :func:`default_read_latency` (2 outside :func:`vertical_window_read_latency`).

    Members
    -------
    i : ``In(pixel_signature(shape))``
        Input pixels.
    o : ``Out(pixel_signature(data.ArrayLayout(shape, taps)))``
        Windows; ``o.payload.data[i]`` is the pixel at row ``y - r + i``
        (clamped), ``sof``/``eol`` those of the centre pixel.
    width : ``In(range(max_width + 1))``
        Frame width (sideband, sampled with the frame's first pixel).
    height : ``In(range(max_height + 1))``
        Frame height (sideband, sampled with the frame's first pixel).
    """

    def __init__(self, shape, taps, max_width, max_height, *, lockstep=False,
                 read_latency=None):
        _check_window(shape, taps)
        check_dimension("max_width", max_width)
        check_dimension("max_height", max_height)
        _check_lockstep(lockstep)
        if read_latency is None:
            read_latency = default_read_latency()
        _check_read_latency(read_latency)
        self._read_latency = read_latency
        self._lockstep = lockstep
        self._shape = shape
        self._taps = taps
        self._max_width = max_width
        self._max_height = max_height
        super().__init__({
            "i": In(pixel_signature(shape)),
            "o": Out(pixel_signature(data.ArrayLayout(shape, taps))),
            "width": In(range(max_width + 1)),
            "height": In(range(max_height + 1)),
        })

    shape = property(lambda self: self._shape)
    lockstep = property(lambda self: self._lockstep)
    taps = property(lambda self: self._taps)
    max_width = property(lambda self: self._max_width)
    max_height = property(lambda self: self._max_height)
    read_latency = property(lambda self: self._read_latency)

    @staticmethod
    def latency_of(taps, read_latency=2):
        """:attr:`latency` of a window of ``taps`` rows: ``2 + read_latency`` clocks (2 for
        one row)."""
        return 2 + read_latency if taps > 1 else 2

    @property
    def latency(self):
        """Clocks from a transfer on ``i`` to a transfer on ``o``, not counting the ``r``-row lag."""
        return self.latency_of(self._taps, self._read_latency)

    def elaborate(self, platform):
        m = Module()
        K = self._taps
        r = (K - 1) // 2
        W_shape = range(self._max_width + 1)
        H_shape = range(self._max_height + 1)

        # Input skid buffer; the geometry travels with each pixel.
        in_layout = data.StructLayout({
            "data": self._shape, "sof": 1, "eol": 1, "width": W_shape, "height": H_shape,
        })
        m.submodules.skid = skid = SkidBuffer(in_layout)
        m.d.comb += [
            skid.i.valid.eq(self.i.valid),
            self.i.ready.eq(skid.i.ready),
            skid.i.payload.data.eq(self.i.payload.data),
            skid.i.payload.sof.eq(self.i.payload.sof),
            skid.i.payload.eol.eq(self.i.payload.eol),
            skid.i.payload.width.eq(self.width),
            skid.i.payload.height.eq(self.height),
        ]
        src = skid.o

        ce = Signal()
        m.d.comb += ce.eq(self.o.ready if self._lockstep else ~self.o.valid | self.o.ready)

        # Source stage: real pixels, or phantom pixels while flushing the last r rows.
        # With line buffers, a frame of width 1 or 2 runs over 3 internal columns: the
        # columns past the frame (`pad`) take no input pixel, write nothing and give no
        # output; they only separate the delayed write of a column from its next read.
        padded = K > 1
        col = Signal(range(max(self._max_width, 3) if padded else self._max_width))
        row = Signal(range(self._max_height + r))   # pushed row; output row is row - r
        flushing = Signal()
        # The frame's geometry as the last column and rows, from its first pixel: the
        # counters compare with registers, no adder or multiplexer in front.
        w_last = Signal(range(self._max_width), name="w_last")      # width - 1
        h_last = Signal(range(self._max_height), name="h_last")     # height - 1
        h_end = Signal(range(self._max_height + r), name="h_end")   # height - 1 + r
        short = Signal()                            # the frame is 1 or 2 pixels wide
        single = Signal()                           # the frame is 1 pixel wide
        start = Signal()
        pad = Signal()
        src_valid = Signal()
        advance = Signal()
        last_col = Signal()
        last_row = Signal()                         # row is the frame's last (row + 1 == H)
        wrap = Signal()
        m.d.comb += [
            start.eq((col == 0) & (row == 0) & ~flushing),
            src_valid.eq((flushing | src.valid) & ~pad),
            src.ready.eq(ce & ~flushing & ~pad),
            advance.eq(ce & (src_valid | pad)),
            # At the frame's first pixel (column 0) the geometry is that on the input.
            last_col.eq(Mux(start, src.payload.width == 1, col == w_last)),
        ]
        if padded:
            # Column 2 exists in every frame; in a frame 1 or 2 pixels wide, columns 1 .. 2
            # or 2 are pad columns and column 2 is the last.  Column 0 never wraps; at any
            # other column the frame's first pixel is past, so w_last, short and single
            # are those of the frame, and so are h_last and h_end at a wrap.
            m.d.comb += [
                pad.eq(short & (col[1] | (single & col[0]))),
                wrap.eq((col != 0) & Mux(short, col[1], col == w_last)),
                last_row.eq(row == h_last),
            ]
        else:
            m.d.comb += [
                wrap.eq(last_col),
                last_row.eq(Mux(start, src.payload.height == 1, row == h_last)),
            ]
        with m.If(advance):
            with m.If(start):
                m.d.sync += [
                    w_last.eq(src.payload.width - 1),
                    h_last.eq(src.payload.height - 1),
                    h_end.eq(src.payload.height - 1 + r),
                    short.eq(src.payload.width < 3),
                    single.eq(src.payload.width == 1),
                ]
            with m.If(wrap):
                m.d.sync += col.eq(0)
                with m.If(flushing):
                    with m.If(row == h_end):
                        m.d.sync += [flushing.eq(0), row.eq(0)]
                    with m.Else():
                        m.d.sync += row.eq(row + 1)
                with m.Elif(last_row):
                    if r > 0:
                        m.d.sync += [flushing.eq(1), row.eq(row + 1)]
                    else:
                        m.d.sync += row.eq(0)
                with m.Else():
                    m.d.sync += row.eq(row + 1)
            with m.Else():
                m.d.sync += col.eq(col + 1)

        meta_layout = data.StructLayout({
            "valid": 1,     # an item (real or phantom) is in this stage
            "out": 1,       # the item produces an output pixel
            "phantom": 1,   # a flush row (below the frame's last row)
            "sof": 1, "eol": 1,
            "col": range(self._max_width),
            "first": 1,     # the frame's first row (pushed row 0)
        })
        meta0 = Signal(meta_layout)
        m.d.comb += [
            meta0.valid.eq(src_valid),
            meta0.out.eq(row >= r),
            meta0.phantom.eq(flushing),
            meta0.sof.eq((row == r) & (col == 0)),
            meta0.eol.eq(last_col),
            meta0.col.eq(col),
            meta0.first.eq(row == 0),
        ]

        if K == 1:
            last_meta, lags = meta0, [Value.cast(src.payload.data)]
        else:
            # Stages 1 and 2: the line buffer word of the item's column is read in stage
            # 0 and registered twice (read_latency=2: nothing between the block RAM and
            # the second register); its row k - 1 is lag k.  At the next clock with ce
            # (every item leaves stage 2 then) the word is written back at the column of
            # the item in stage 2, shifted by one row: row 0 the item's pixel (lag 0),
            # row k its lag k.  Column x is read again W - 2 >= 1 clocks of ce later
            # (the pad columns if W < 3), so lag k of pushed row n is lag k - 1 of row
            # n - 1.  Bottom edge: in the flush rows row 0 keeps its word's row 0, so it
            # holds the frame's last row, and lag 0 is replaced by it; the other rows go
            # on shifting these copies, so that lag k of pushed row n is row min(n - k,
            # H - 1).  Top edge: in the frame's first row, rows 1 .. r of the word are
            # its pixel too, so that lag k of pushed row n is row max(n - k, 0) wherever
            # it is a tap (n >= r, k <= 2 * r: row p of row 0's word is lag p + n at row
            # n, a tap only if p <= r; its older rows, of the previous frame, shift out
            # unused).  The output taps are then lags, each a
            # register, with no multiplexer between the block RAM and the output
            # register: the block RAM's slow clock-to-out (4.3 ns on ECP5) goes straight
            # into a register.
            # With read_latency=1 there is no stage 2: the word is registered once and
            # written back one clock after its read, from stage 1 (a valid item there
            # entered 1 clock of ce before the one in stage 0: still another column).
            RL = self._read_latency
            meta1 = Signal(meta_layout, name="meta1")
            lag0 = Signal(self._shape, name="lag0")
            if RL == 2:
                meta2 = Signal(meta_layout, name="meta2")
                lag0_1 = Signal(self._shape, name="lag0_1")
                with m.If(ce):
                    m.d.sync += [
                        meta1.eq(meta0), meta2.eq(meta1),
                        lag0_1.eq(src.payload.data), lag0.eq(lag0_1),
                    ]
                busy = meta0.valid | meta1.valid | meta2.valid
            else:
                meta2 = meta1
                with m.If(ce):
                    m.d.sync += [meta1.eq(meta0), lag0.eq(src.payload.data)]
                busy = meta0.valid | meta1.valid
            # One line buffer holds all K - 1 older rows of a column in one word (one
            # memory: its width fills the block RAMs better than K - 1 narrow ones),
            # read at the item's column in stage 0 and written back RL clocks later,
            # shifted by one row, at the column of the item in stage RL (meta2 is meta1
            # when RL = 1).  A valid item in stage RL entered RL clocks of ce before the
            # one in stage 0, so its column differs (3 or more internal columns; the
            # first column of a frame follows the last one, or pad columns, of the one
            # before): no read of a valid item collides with a write (collision_free).
            rows = data.ArrayLayout(self._shape, K - 1)
            m.submodules.lines = lb = LineBuffer(rows, self._max_width, separate_w_addr=True,
                                                 read_latency=RL, collision_free=True)
            old = lb.r_data
            lag0_clamped = Signal(self._shape, name="lag0_clamped")
            shifted = [Value.cast(lag0_clamped)]
            for k in range(1, K - 1):
                shifted.append(Mux(meta2.first, lag0, old[k - 1]) if k <= r
                               else Value.cast(old[k - 1]))
            m.d.comb += [
                lb.en.eq(ce & busy),
                lb.w_en.eq(meta2.valid),
                lb.addr.eq(meta0.col),
                lb.w_addr.eq(meta2.col),
                lag0_clamped.eq(Mux(meta2.phantom, old[0], lag0)),
                lb.w_data.eq(Cat(*shifted)),
            ]
            last_meta = meta2
            lags = [Value.cast(lag0_clamped)] + [Value.cast(old[k]) for k in range(K - 1)]

        # Output: tap i is lag K - 1 - i (the centre, tap r, is lag r).
        with m.If(ce):
            m.d.sync += [
                self.o.valid.eq(last_meta.valid & last_meta.out),
                self.o.payload.sof.eq(last_meta.sof),
                self.o.payload.eol.eq(last_meta.eol),
            ]
            for i in range(K):
                m.d.sync += self.o.payload.data[i].eq(lags[K - 1 - i])

        return m
