"""One pass of a separable filter: window, integer dot product, round, saturate."""

import operator

from amaranth.hdl import Const, Module, Shape, Signal, signed
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.golden.fixedpoint import Interval

from ridgeflow.hdl.arith.adder_tree import pipelined_sum, tree_levels
from ridgeflow.hdl.arith.fixed import const_multiply, to_signed
from ridgeflow.hdl.arith.fixed import saturate as hw_saturate
from ridgeflow.hdl.stream.line_buffer import MAX_WIDTH_LIMIT, check_dimension
from ridgeflow.hdl.stream.pixel import pixel_signature
from ridgeflow.hdl.stream.window import (MAX_TAPS, HorizontalWindow, VerticalWindow,
                                         default_read_latency)

__all__ = ["FIR1D"]


def _channels(in_shape):
    """``(keys, shapes)`` of the channels of ``in_shape``; ``keys`` is ``[None]`` for one."""
    def integer(shape):
        # A plain integer shape (not a layout, enum or other shape-castable).
        if isinstance(shape, (Shape, int, range)):
            return Shape.cast(shape)
        return None

    if isinstance(in_shape, data.StructLayout):
        keys = list(in_shape.members)
        shapes = [integer(in_shape.members[k]) for k in keys]
    elif isinstance(in_shape, data.ArrayLayout):
        keys = list(range(in_shape.length))
        shapes = [integer(in_shape.elem_shape)] * in_shape.length
    else:
        keys = [None]
        shapes = [integer(in_shape)]
    if not keys or any(s is None or s.width == 0 for s in shapes):
        raise TypeError(f"Input shape must be an integer shape, or a struct or array layout of "
                        f"integer shapes, not {in_shape!r}")
    return keys, shapes


def _range_of(shape):
    if shape.signed:
        return Interval(-(1 << (shape.width - 1)), (1 << (shape.width - 1)) - 1)
    return Interval(0, (1 << shape.width) - 1)


class FIR1D(wiring.Component):
    """One pass of a separable filter along ``x`` or ``y``, for one or several channels.

    For every pixel and channel::

        o = saturate(round_shift(sum_i(taps_coeffs[i] * window[i]), shift), out_bits)

    where ``window`` is the edge-replicated ``len(taps_coeffs)``-tap window of
    :class:`~ridgeflow.hdl.stream.window.HorizontalWindow` (``direction="x"``, ``window[0]``
    the leftmost pixel) or :class:`~ridgeflow.hdl.stream.window.VerticalWindow`
    (``direction="y"``, ``window[0]`` the topmost), and ``round_shift`` /
    ``saturate`` follow :mod:`ridgeflow.golden.fixedpoint` (round half up; clamp to
    ``signed(out_bits)``).  All channels share one window.

    Fixed-point formats: input channels are integers of ``in_shape`` (signed
    or unsigned); coefficients are integers (scale ``2**shift`` implied);
    products and the sum are exact (widths from interval arithmetic, no
    overflow possible); the output is ``signed(out_bits)``.  The rounding
    constant ``2**(shift-1)`` is added in the adder tree.  When the output
    range provably fits in ``out_bits`` no saturation logic is built; with
    ``saturate=False`` it *must* fit, or the constructor raises.

    Pipeline (all stages share one clock enable, ``ce = ~o.valid | o.ready``):
    the window (``lockstep``: under the same clock enable), a registered
    multiply stage (one product per non-zero coefficient and channel, shifts
    and adds of the coefficient's signed digits, :func:`~ridgeflow.hdl.arith.fixed.const_multiply`: no DSP block), an adder tree of
    :attr:`sum_levels` registered levels (:func:`~ridgeflow.hdl.arith.adder_tree.pipelined_sum`:
    the products and the rounding constant added in pairs, every adder a carry
    chain; one flat sum of many terms would become a carry-save tree that
    costs about five times the LUTs on Virtex-4), and the output register
    (shift and saturation).  When every non-zero coefficient is a positive
    power of two (:attr:`shift_only`, e.g. ``[1 2 4 4 4 2 1]``), the products
    are the window's output register shifted, wires: the multiply stage is
    left out (its registers would be shifted copies of that register: 1,191
    FFs in each tensor pass of ``improved`` on Virtex-4) and the first adder
    level adds the shifted taps.

    Latency (transfer on ``i`` to transfer on ``o``): the window's
    (:attr:`HorizontalWindow.latency <ridgeflow.hdl.stream.window.HorizontalWindow.latency>` = 2,
    :attr:`VerticalWindow.latency <ridgeflow.hdl.stream.window.VerticalWindow.latency>` = 4, 2 for
    one tap, one less inside
    :func:`~ridgeflow.hdl.stream.window.vertical_window_read_latency` ``(1)``, whose
    value at construction the ``"y"`` pass keeps) plus ``P + L + 1`` clocks, ``P`` = 1 for the multiply stage (0 if
    :attr:`shift_only`), ``L`` = :attr:`sum_levels` = ``ceil(log2(n))`` (at
    least 1) for ``n`` non-zero coefficients plus the rounding constant (e.g.
    3 for ``[3 3 4 3 3]`` with a shift, 4 for an 11-tap mask), i.e. ``r + 3 +
    P + L`` clocks for ``"x"`` and ``r`` rows + ``5 + P + L`` clocks for
    ``"y"`` (two less for one tap) at full rate (``r = (taps - 1) // 2``; see
    :attr:`latency`): e.g. ``r + 7`` clocks and ``r`` rows + 9 clocks for the
    11-tap tensor mask of ``improved`` (``[1 2 2 4 4 4 4 4 2 2 1]``, a shift,
    ``P`` = 0, ``L`` = 4).
    Throughput: one pixel per clock, rows back to back (1/3 and 2/3 rate for
    frames of width 1 and 2 in ``"y"``); a ``"y"`` pass flushes ``r`` rows
    after each frame by itself (see
    :class:`~ridgeflow.hdl.stream.window.VerticalWindow`).

    Parameters
    ----------
    taps_coeffs : sequence of int
        Filter coefficients, odd count, 1 to 15.
    in_shape : shape-like
        Integer shape of the input data, or a :class:`~amaranth.lib.data.StructLayout`
        / :class:`~amaranth.lib.data.ArrayLayout` of integer shapes to filter
        several channels at once (e.g. three ``signed(8)`` derivatives).
    shift : int
        Right shift with rounding applied to the sum, ``>= 0``.
    out_bits : int
        Output width (signed), 1 to 64.
    direction : ``"x"`` or ``"y"``
        Filter along rows (``"x"``) or columns (``"y"``).
    max_width, max_height : int
        Largest frame size, 1 to 4096; required for ``"y"`` (line buffer
        depth), default 4096 for ``"x"`` (only the ``width``/``height`` port
        widths depend on them).
    saturate : bool
        Clamp the result to ``signed(out_bits)``.  If false, the result range
        must fit (checked).
    centre : sequence of str
        Fields of a :class:`~amaranth.lib.data.StructLayout` ``in_shape`` that
        are not filtered but passed on from the window's centre tap (e.g. a
        pixel's valid flag), unchanged and in step with the filtered channels;
        they keep their own shapes in ``out_shape``.  Default: none.

    Members
    -------
    i : ``In(pixel_signature(in_shape))``
        Input pixels.
    o : ``Out(pixel_signature(out_shape))``
        Filtered pixels; ``out_shape`` is ``signed(out_bits)``, or the same
        struct/array as ``in_shape`` with every filtered channel
        ``signed(out_bits)`` (the ``centre`` fields as they were).
    width : ``In(range(max_width + 1))``
        Frame width, used by ``"y"`` (see :class:`~ridgeflow.hdl.stream.window.VerticalWindow`);
        unused by ``"x"`` (rows end at ``eol``), present so that both
        directions have the same ports.
    height : ``In(range(max_height + 1))``
        Frame height, as ``width``.
    """

    def __init__(self, taps_coeffs, in_shape, shift, out_bits, direction="x",
                 max_width=None, max_height=None, saturate=True, centre=()):
        try:
            coeffs = [operator.index(c) for c in taps_coeffs]
        except TypeError as e:
            raise TypeError(f"Filter coefficients must be a sequence of integers, not "
                            f"{taps_coeffs!r}") from e
        if len(coeffs) % 2 == 0 or not 1 <= len(coeffs) <= MAX_TAPS:
            raise ValueError(f"Number of filter coefficients must be odd and between 1 and "
                             f"{MAX_TAPS}, not {len(coeffs)}")
        if isinstance(centre, str):
            centre = (centre,)
        centre = tuple(centre)
        if centre:
            if not isinstance(in_shape, data.StructLayout):
                raise TypeError(f"centre fields need a struct layout input shape, not "
                                f"{in_shape!r}")
            unknown = [k for k in centre if k not in in_shape.members]
            if unknown:
                raise ValueError(f"centre field {unknown[0]!r} is not a field of the input "
                                 f"(fields: {', '.join(in_shape.members)})")
            if len(set(centre)) == len(in_shape.members):
                raise ValueError("every field is a centre field: nothing to filter")
            filtered = data.StructLayout({k: v for k, v in in_shape.members.items()
                                          if k not in centre})
            keys, shapes = _channels(filtered)
        else:
            keys, shapes = _channels(in_shape)
        if not isinstance(shift, int) or isinstance(shift, bool) or shift < 0:
            raise ValueError(f"Shift must be a non-negative integer, not {shift!r}")
        if not isinstance(out_bits, int) or isinstance(out_bits, bool) or not 1 <= out_bits <= 64:
            raise ValueError(f"Output width must be an integer between 1 and 64, not "
                             f"{out_bits!r}")
        if direction not in ("x", "y"):
            raise ValueError(f"Direction must be 'x' or 'y', not {direction!r}")
        for name, value in (("max_width", max_width), ("max_height", max_height)):
            if value is None:
                if direction == "y":
                    raise TypeError(f"{name} is required for direction 'y'")
            else:
                check_dimension(name, value)
        if max_width is None:
            max_width = MAX_WIDTH_LIMIT
        if max_height is None:
            max_height = MAX_WIDTH_LIMIT
        if not isinstance(saturate, bool):
            raise TypeError(f"saturate must be a bool, not {saturate!r}")

        self._coeffs = tuple(coeffs)
        self._in_shape = in_shape
        self._keys = keys
        self._shapes = shapes
        self._centre = tuple(k for k in in_shape.members if k in centre) if centre else ()
        self._shift = shift
        self._out_bits = out_bits
        self._direction = direction
        self._read_latency = default_read_latency()
        self._max_width = max_width
        self._max_height = max_height

        bias = (1 << (shift - 1)) if shift else 0
        self._bias = bias
        self._acc_ranges = [_range_of(s).dot(coeffs) + Interval(bias, bias) for s in shapes]
        self._out_ranges = [Interval(a.lo >> shift, a.hi >> shift) for a in self._acc_ranges]
        fits = all(r.fits(out_bits) for r in self._out_ranges)
        if not saturate and not fits:
            bad = next(r for r in self._out_ranges if not r.fits(out_bits))
            raise ValueError(f"Output range [{bad.lo}, {bad.hi}] does not fit in "
                             f"signed({out_bits}); use saturate=True or a wider output")
        self._saturate = saturate and not fits

        out_elem = signed(out_bits)
        if isinstance(in_shape, data.StructLayout):
            out_shape = data.StructLayout({k: v if k in centre else out_elem
                                           for k, v in in_shape.members.items()})
        elif isinstance(in_shape, data.ArrayLayout):
            out_shape = data.ArrayLayout(out_elem, len(keys))
        else:
            out_shape = out_elem
        self._out_shape = out_shape

        super().__init__({
            "i": In(pixel_signature(in_shape)),
            "o": Out(pixel_signature(out_shape)),
            "width": In(range(max_width + 1)),
            "height": In(range(max_height + 1)),
        })

    coeffs = property(lambda self: self._coeffs)
    in_shape = property(lambda self: self._in_shape)
    out_shape = property(lambda self: self._out_shape)
    shift = property(lambda self: self._shift)
    out_bits = property(lambda self: self._out_bits)
    direction = property(lambda self: self._direction)
    taps = property(lambda self: len(self._coeffs))
    centre = property(lambda self: self._centre)

    @property
    def can_saturate(self):
        """Whether a saturator is built (the result range exceeds ``signed(out_bits)``)."""
        return self._saturate

    @property
    def out_ranges(self):
        """Per channel, the :class:`~ridgeflow.golden.fixedpoint.Interval` of the result before saturation."""
        return list(self._out_ranges)

    @property
    def shift_only(self):
        """Whether every non-zero coefficient is a positive power of two: the products
        are then shifted window taps, wires, and get no register stage of their own."""
        return all(c > 0 and c & (c - 1) == 0 for c in self._coeffs if c)

    @property
    def latency(self):
        """Clocks from a transfer on ``i`` to a transfer on ``o``, not counting the window's lag."""
        if self._direction == "x":
            window = HorizontalWindow.latency
        else:
            window = VerticalWindow.latency_of(self.taps, self._read_latency)
        return window + (1 if self.shift_only else 2) + self.sum_levels

    @property
    def sum_levels(self):
        """Register levels of the adder tree (:func:`~ridgeflow.hdl.arith.adder_tree.tree_levels` of the
        non-zero coefficients, plus the rounding constant)."""
        return tree_levels(sum(1 for c in self._coeffs if c) + (1 if self._bias else 0))

    def elaborate(self, platform):
        m = Module()
        K = self.taps

        # lockstep: the window is the first stage under this block's clock enable (one
        # logic level from o.ready to every enable, the window's included).
        if self._direction == "x":
            win = HorizontalWindow(self._in_shape, K, self._max_width, lockstep=True)
        else:
            win = VerticalWindow(self._in_shape, K, self._max_width, self._max_height,
                                 lockstep=True, read_latency=self._read_latency)
            m.d.comb += [win.width.eq(self.width), win.height.eq(self.height)]
        m.submodules.window = win
        wiring.connect(m, wiring.flipped(self.i), win.i)

        ce = Signal()
        m.d.comb += [
            ce.eq(~self.o.valid | self.o.ready),
            win.o.ready.eq(ce),
        ]

        def tap(k, key):
            value = win.o.payload.data[k]
            return value if key is None else value[key]

        def out_field(key):
            return self.o.payload.data if key is None else self.o.payload.data[key]

        # Stage 1: products (none if they are all shifts of the window's output register).
        # Then sum_levels stages: adder tree of the products and the rounding constant.
        # Last stage: shift, saturate.
        product_stages = 0 if self.shift_only else 1
        flags = [(win.o.valid, win.o.payload.sof, win.o.payload.eol)]
        for k in range(1, 1 + product_stages + self.sum_levels):
            stage = (Signal(name=f"valid{k}"), Signal(name=f"sof{k}"), Signal(name=f"eol{k}"))
            with m.If(ce):
                m.d.sync += [a.eq(b) for a, b in zip(stage, flags[-1])]
            flags.append(stage)
        with m.If(ce):
            m.d.sync += [a.eq(b) for a, b in zip(
                (self.o.valid, self.o.payload.sof, self.o.payload.eol), flags[-1])]
        # Centre fields: the window's centre tap, delayed as far as the sums.
        for key in self._centre:
            value = tap(K // 2, key)
            for k in range(1, 1 + product_stages + self.sum_levels):
                nxt = Signal(value.shape(), name=f"centre_{key}{k}")
                with m.If(ce):
                    m.d.sync += nxt.eq(value)
                value = nxt
            with m.If(ce):
                m.d.sync += out_field(key).eq(value)

        for ch, (key, shape) in enumerate(zip(self._keys, self._shapes)):
            suffix = "" if key is None else f"_{key}"
            in_range = _range_of(shape)
            products = []
            for k, c in enumerate(self._coeffs):
                if c == 0:
                    continue
                bits = in_range.scale(c).bits
                product = const_multiply(tap(k, key), c, width=bits)
                p = Signal(signed(bits), name=f"prod{suffix}_{k}")
                if product_stages:
                    with m.If(ce):
                        m.d.sync += p.eq(product)
                else:
                    m.d.comb += p.eq(product)       # a shifted tap: a wire into the tree
                products.append((p, in_range.scale(c)))
            if self._bias:
                bias = Interval(self._bias, self._bias)
                products.append((Const(self._bias, signed(bias.bits)), bias))
            acc, _ = pipelined_sum(m, ce, products, name=f"acc{suffix}")
            shifted = acc >> self._shift
            if self._saturate:
                result = hw_saturate(shifted, self._out_bits)
            else:
                result = to_signed(shifted, self._out_bits)
            with m.If(ce):
                m.d.sync += out_field(key).eq(result)

        return m
