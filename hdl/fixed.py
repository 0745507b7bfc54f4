"""Fixed-point helpers for the hardware, mirroring :mod:`golden.fixedpoint`.

The project-wide convention (see :mod:`golden.fixedpoint`):

* every division by ``2**s`` rounds *half up*: ``(x + 2**(s-1)) >> s`` with an
  arithmetic (flooring) shift, ``s == 0`` being the identity;
* every saturation clamps to the range of a ``bits``-bit two's-complement
  integer, ``[-2**(bits-1), 2**(bits-1) - 1]``.

All functions here are **combinational**: they build Amaranth expressions and
add no registers (latency 0).  Place a register after them where timing needs
one.  Their widths are exact (no bit is ever lost before the final
saturation), so they agree bit for bit with the golden model for every input
value of the given shapes.
"""

from amaranth.hdl import Cat, Const, Mux, Value, signed

__all__ = ["round_shift", "saturate", "to_signed", "value_bounds"]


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
