"""Fixed-point helpers for the hardware, mirroring :mod:`ridgeflow.golden.fixedpoint`.

The project-wide convention (see :mod:`ridgeflow.golden.fixedpoint`):

* every division by ``2**s`` rounds *half up*: ``(x + 2**(s-1)) >> s`` with an
  arithmetic (flooring) shift, ``s == 0`` being the identity;
* every saturation clamps to the range of a ``bits``-bit two's-complement
  integer, ``[-2**(bits-1), 2**(bits-1) - 1]``.

All functions here are **combinational**: they build Amaranth expressions and
add no registers (latency 0).  Place a register after them where timing needs
one.  Their widths are exact (no bit is ever lost before the final
saturation), so they agree bit for bit with the golden model for every input
value of the given shapes.

Multiplies by constants (:func:`const_multiply`, :func:`const_dot`) are built
from shifts and adds of the canonical signed digit recoding of the constant
(:func:`csd_digits`), so that synthesis maps them to carry chains and not to
DSP48 / MULT18X18 blocks.
"""

import operator

from amaranth.hdl import Cat, Const, Mux, Shape, Value, signed

__all__ = ["add_with_carry", "bit_length", "const_dot", "const_multiply", "csd_digits",
           "nonrestoring_step", "round_shift", "saturate", "to_signed", "value_bounds"]


def value_bounds(value):
    """Return ``(lo, hi)``: the range of integers representable by ``value``'s shape."""
    shape = Value.cast(value).shape()
    if shape.width == 0:
        return 0, 0
    if shape.signed:
        return -(1 << (shape.width - 1)), (1 << (shape.width - 1)) - 1
    return 0, (1 << shape.width) - 1


def to_signed(value, bits):
    """Re-type ``value`` as ``signed(bits)``, preserving its integer value.

    The caller guarantees that the value fits (this is not checked at run
    time); bits above ``bits`` are dropped, narrower values are sign- or
    zero-extended.  Combinational, latency 0.
    """
    if not isinstance(bits, int) or bits < 1:
        raise ValueError(f"Width must be a positive integer, not {bits!r}")
    value = Value.cast(value)
    shape = value.shape()
    width = shape.width
    if width >= bits:
        return value[:bits].as_signed()
    if shape.signed and width > 0:
        fill = value[-1].replicate(bits - width)
    else:
        fill = Const(0, bits - width)
    return Cat(value, fill).as_signed()


def round_shift(value, s):
    """Divide ``value`` by ``2**s`` rounding half up: ``(value + 2**(s-1)) >> s``.

    Parameters
    ----------
    value : value-like
        Signed or unsigned integer value.  Signed values are shifted
        arithmetically (floor), exactly like Python's and numpy's ``>>``.
    s : int
        Shift, ``>= 0``; ``0`` returns ``value`` unchanged.

    Returns
    -------
    :class:`~amaranth.hdl.Value`
        Exact result; the addition widens by one bit first, so it never
        overflows.  Combinational, latency 0.

    Raises
    ------
    ValueError
        If ``s`` is not a non-negative integer.
    """
    if not isinstance(s, int) or isinstance(s, bool) or s < 0:
        raise ValueError(f"Shift must be a non-negative integer, not {s!r}")
    value = Value.cast(value)
    if s == 0:
        return value
    return (value + Const(1 << (s - 1))) >> s


def bit_length(value):
    """The position of the leading one plus one (0 for 0): a priority encoder.

    Exactly :func:`ridgeflow.golden.flow.ridge.bit_length` (``int.bit_length``)
    of the value's bits read as an unsigned integer.  A tree: the upper part
    (the top ``n - 2^(ceil(log2 n) - 1)`` bits) decides, by an OR of its bits,
    whether its own encoding plus the lower part's width or the lower part's
    encoding is the result, so the depth is ``ceil(log2 n)`` multiplexers.

    Parameters
    ----------
    value : value-like
        ``n`` bits, ``n >= 1``; a signed value is read as its bits.

    Returns
    -------
    :class:`~amaranth.hdl.Value`
        Unsigned, ``0 .. n``.  Combinational, latency 0.
    """
    value = Value.cast(value).as_unsigned()
    n = len(value)
    if n < 1:
        raise ValueError("bit_length needs at least one bit")
    if n == 1:
        return value
    low = 1 << ((n - 1).bit_length() - 1)
    hi, lo = value[low:], value[:low]
    return Mux(hi.any(), low + bit_length(hi), bit_length(lo))


def saturate(value, bits):
    """Clamp ``value`` to the range of a ``bits``-bit signed integer.

    Parameters
    ----------
    value : value-like
        Signed or unsigned integer value of any width.
    bits : int
        Output width, ``>= 1``.

    Returns
    -------
    :class:`~amaranth.hdl.Value` of shape ``signed(bits)``
        ``min(max(value, -2**(bits-1)), 2**(bits-1) - 1)``.  A comparison that
        cannot fire for the value's shape is left out, so saturating a value
        that already fits costs no logic.  Combinational, latency 0.

    Raises
    ------
    ValueError
        If ``bits`` is not a positive integer.
    """
    if not isinstance(bits, int) or isinstance(bits, bool) or bits < 1:
        raise ValueError(f"Width must be a positive integer, not {bits!r}")
    value = Value.cast(value)
    lo, hi = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
    vlo, vhi = value_bounds(value)
    result = value
    if vhi > hi:
        result = Mux(value > hi, Const(hi, signed(bits)), result)
    if vlo < lo:
        result = Mux(value < lo, Const(lo, signed(bits)), result)
    return to_signed(result, bits)


def _check_constant(constant):
    if isinstance(constant, bool):
        raise TypeError(f"Constant must be an integer, not {constant!r}")
    try:
        return operator.index(constant)
    except TypeError:
        raise TypeError(f"Constant must be an integer, not {constant!r}") from None


def csd_digits(constant):
    """Canonical signed digit recoding (non-adjacent form) of an integer.

    Parameters
    ----------
    constant : int
        Any integer, negative or zero included.

    Returns
    -------
    list of (int, int)
        ``(shift, sign)`` pairs, ``sign`` +1 or -1, shifts increasing and no
        two adjacent, with ``sum(sign << shift) == constant``; the fewest
        non-zero digits of any signed binary form (``7 -> 8 - 1``, ``6 -> 8 -
        2``, ``-8 -> -8``, ``0 -> []``).  The digit of the largest shift has
        the sign of ``constant``.

    Raises
    ------
    TypeError
        If ``constant`` is not an integer.
    """
    n = _check_constant(constant)
    digits, s = [], 0
    while n:
        if n & 1:
            d = 2 - (n & 3)         # +1 if n = 1 (mod 4), -1 if n = 3 (mod 4)
            digits.append((s, d))
            n -= d
        n >>= 1
        s += 1
    return digits


def _extend(value, width):
    """``value`` sign- or zero-extended (or truncated) to ``width`` unsigned bits."""
    if len(value) >= width:
        return value if len(value) == width and not value.shape().signed else value[:width]
    fill = value[-1] if value.shape().signed and len(value) else Const(0, 1)
    return Cat(value, fill.replicate(width - len(value)))


def add_with_carry(a, b, carry, width):
    """``(a + b + carry) mod 2**width`` on one carry chain (unsigned bits).

    ``carry`` (1 bit) enters as the chain's carry in: the sum is
    ``(Cat(carry, a) + Cat(carry, b)) >> 1``, one adder one bit wider, where
    ``a + b + carry`` would be two.  ``a`` and ``b`` are zero- or
    sign-extended (or truncated) to ``width``.  On Xilinx carry chains each
    bit's LUT computes ``a XOR b`` and ``a`` feeds the carry multiplexer, so a
    constant or register ``a`` and a ``b`` of one LUT's logic (``x ^ s``)
    cost one LUT per bit.  Combinational, latency 0.
    """
    total = Cat(carry, _extend(Value.cast(a), width)) + \
        Cat(carry, _extend(Value.cast(b), width))
    return total[1:width + 1]


def nonrestoring_step(part, bit, divisor):
    """One step of a non-restoring division: ``(new part, quotient bit)``.

    ``part`` is the signed partial remainder (``len(divisor) + 1`` bits, in
    ``[-divisor, divisor)``), ``bit`` the next dividend bit brought down,
    ``divisor`` unsigned.  The step forms ``2 part + bit`` and subtracts the
    divisor where ``part >= 0``, adds it where ``part < 0``; the quotient bit
    is 1 where the new remainder is ``>= 0``: exactly the bit a restoring
    step takes (which subtracts only where it fits and keeps the remainder
    otherwise), so the quotient bits are the same, and no final correction is
    needed for them.  The add/subtract choice is folded into the operand
    (``divisor ^ sub``, carry in ``sub``): one carry chain of ``len(part)``
    bits and no multiplexer, about half the LUTs of a restoring step.
    """
    p_bits = len(part)
    if len(divisor) != p_bits - 1:
        raise ValueError(f"the partial remainder needs {len(divisor) + 1} bits for a "
                         f"{len(divisor)}-bit divisor, not {p_bits}")
    sub = ~part[-1]
    shifted = Cat(bit, part[:p_bits - 1])                      # 2 part + bit
    operand = Cat(divisor ^ sub.replicate(p_bits - 1), sub)   # +-divisor, less the carry
    new = add_with_carry(shifted, operand, sub, p_bits)
    return new.as_signed(), ~new[-1]


def _adder_digits(constant):
    """:func:`csd_digits`, but a lowest ``4 - 1`` becomes ``2 + 1`` (as many digits,
    and a lowest digit of +1 leaves the product's low bits to wires)."""
    digits = csd_digits(constant)
    if len(digits) >= 2 and digits[0][1] < 0 and digits[1] == (digits[0][0] + 2, 1):
        s = digits[0][0]
        digits[:2] = [(s, 1), (s + 1, 1)]
    return digits


def const_dot(values, constants, width=None):
    """``sum(c * v for v, c in zip(values, constants))`` from shifts and adds.

    Every constant is recoded into signed digits (:func:`csd_digits`, with a
    lowest ``4 - 1`` taken as ``2 + 1``: as many digits, and a lowest digit of
    +1 leaves the low bits of the result to wires); each digit is the value
    shifted left, and all of them go into one sum, additions first (from the
    lowest shift up), then subtractions.  A power-of-two constant is a shift,
    ``1`` a wire, ``0`` no term at all; ``7 v = 8 v - v`` costs one adder.
    Low bits that are zero in every term (the common power-of-two factor of the
    constants) are wired, not added.  Values whose constants have the same
    magnitude of more than one digit are added or subtracted first and
    multiplied once (``17 a - 136 b + 136 d - 17 e = 17 (a - e) + 136 (d -
    b)``).  One or two terms (one adder at most: a
    multiply by any constant of two signed digits) are plain Amaranth
    arithmetic, which a cycle simulator evaluates with one sign extension per
    operand; more terms are a flat sum modulo ``2**width``, every term extended
    once to the result width (after Yosys' ``alumacc`` that costs fewer LUTs
    than a chain of widening partial sums).

    Fixed-point formats: integers; the constants have no implied scale (apply
    one with :func:`round_shift` afterwards).

    Parameters
    ----------
    values : sequence of value-like
        Signed or unsigned integer values.
    constants : sequence of int
        As many integer constants as ``values``, any sign.
    width : int or None
        ``None`` for the exact result (the smallest width of the result's
        signedness that holds the range of the sum over every input value);
        otherwise the result's width, ``>= 1``: the sum modulo ``2**width``,
        the same bits as assigning the exact sum to a signal of that width.

    Returns
    -------
    :class:`~amaranth.hdl.Value`
        Signed if any value is signed or any constant negative, else
        unsigned.  Combinational, latency 0.

    Raises
    ------
    TypeError
        If a constant is not an integer.
    ValueError
        If ``values`` and ``constants`` differ in length, or ``width`` is not a
        positive integer.
    """
    values = [Value.cast(v) for v in values]
    constants = [_check_constant(c) for c in constants]
    if len(values) != len(constants):
        raise ValueError(f"Need one constant per value, not {len(constants)} constants for "
                         f"{len(values)} values")
    if width is not None and (not isinstance(width, int) or isinstance(width, bool)
                              or width < 1):
        raise ValueError(f"Width must be a positive integer, not {width!r}")
    is_signed = any(v.shape().signed or c < 0 for v, c in zip(values, constants))
    pairs = [(v, c) for v, c in zip(values, constants) if c and len(v)]
    if width is None:
        lo = hi = 0
        for v, c in pairs:
            vlo, vhi = value_bounds(v)
            lo += min(vlo * c, vhi * c)
            hi += max(vlo * c, vhi * c)
        if is_signed:
            width = max((~lo).bit_length() if lo < 0 else lo.bit_length(),
                        (~hi).bit_length() if hi < 0 else hi.bit_length()) + 1
        else:
            width = max(hi.bit_length(), 1)
    # Values whose constants have the same magnitude of several digits are added (or
    # subtracted) first and multiplied once: 17 a - 17 b = 17 (a - b).
    groups = {}
    for v, c in pairs:
        groups.setdefault(abs(c), []).append((v, c))
    grouped = any(len(g) > 1 and len(csd_digits(m)) > 1 for m, g in groups.items())
    if grouped:
        pairs = []
        for m, g in groups.items():
            if len(g) > 1 and len(csd_digits(m)) > 1:
                g = sorted(g, key=lambda vc: vc[1] < 0)     # a positive one first
                lead = g[0][1]
                pairs.append((const_dot([v for v, _ in g], [c // lead for _, c in g]), lead))
            else:
                pairs += g
    shape = Shape(width, is_signed)
    # (shift, sign, value); digits at or above ``width`` add nothing modulo 2**width.
    terms = sorted(((s, d, v) for v, c in pairs for s, d in _adder_digits(c) if s < width),
                   key=lambda t: t[0])
    if not terms:
        return Const(0, shape)
    low = terms[0][0]
    n = width - low
    if len(terms) <= 2 or grouped:
        # One adder at most, or terms that are expressions (the grouped sums, which a
        # copy of their sign bit would copy whole): plain Amaranth arithmetic, every
        # partial sum wrapped to n bits (a cycle simulator sign-extends an operand in
        # one operation).
        (d0, v0), *rest = [(d, v << (s - low) if s > low else v) for s, d, v in terms]

        def wrap(x):
            return x[:n] if len(x) > n else x   # a narrower sum is exact and keeps its sign

        acc = wrap(v0 if d0 > 0 else -v0)
        for k, (d1, v1) in enumerate(rest):
            acc = wrap(v1 - v0 if k == 0 and d0 < 0 < d1 else acc + v1 if d1 > 0 else acc - v1)
        if len(acc) < n:
            acc = _extend(acc, n)
    else:
        # A flat sum modulo 2**n: every term extended once to n bits, every partial
        # sum n bits wide (a chain of widening partial sums costs more LUTs).
        def term(s, v):
            return Cat(Const(0, s - low), _extend(v, n - s + low)) if s > low \
                else _extend(v, n)

        plus = [term(s, v) for s, d, v in terms if d > 0]
        minus = [term(s, v) for s, d, v in terms if d < 0]
        acc = plus[0] if plus else (Const(0, n) - minus.pop(0))[:n]
        for t in plus[1:]:
            acc = (acc + t)[:n]
        for t in minus:
            acc = (acc - t)[:n]
    if low:
        acc = Cat(Const(0, low), acc)
    if acc.shape() == shape:
        return acc
    return acc.as_signed() if is_signed else acc.as_unsigned()


def const_multiply(value, constant, width=None):
    """``value * constant`` from shifts and adds: :func:`const_dot` of one term.

    ``constant`` is recoded into signed digits (:func:`csd_digits`): ``7 v =
    8 v - v`` (one adder), ``3 v = 2 v + v``, ``5 v = 4 v + v``, ``6 v = (2 v +
    v) << 1``; a power of two is a shift, ``1`` a wire, ``0`` the constant 0.

    Parameters
    ----------
    value : value-like
        Signed or unsigned integer value.
    constant : int
        Integer constant, any sign.
    width : int or None
        ``None`` for the exact product; otherwise the result's width, ``>= 1``
        (the product modulo ``2**width``).

    Returns
    -------
    :class:`~amaranth.hdl.Value`
        Signed if ``value`` is signed or ``constant`` negative, else unsigned;
        exact (by default) for every value of ``value``'s shape.
        Combinational, latency 0.

    Raises
    ------
    TypeError
        If ``constant`` is not an integer.
    ValueError
        If ``width`` is not a positive integer.
    """
    return const_dot([value], [constant], width)
