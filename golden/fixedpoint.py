"""The project-wide fixed-point conventions.

Every "divide by 2^s with rounding" in ridgeflow is *round half up*: add
``2**(s-1)`` and shift right arithmetically (floor).  Every saturation clamps to
the range of a two's-complement signed integer of ``bits`` bits,
``[-2**(bits-1), 2**(bits-1) - 1]``, unless a stage states another range.
The hardware (``hdl/``) implements exactly these functions; the integer golden
model (:mod:`golden.fixed`) is written in terms of them.

Interval arithmetic (:class:`Interval`) is used to prove, at elaboration time,
which saturators can clip and how wide each signal must be.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "round_shift", "saturate", "signed_range", "Interval", "signed_bits_for",
    "SaturationReport",
]


def signed_range(bits: int) -> tuple[int, int]:
    """Return ``(lo, hi)`` of a ``bits``-bit two's-complement integer."""
    if not isinstance(bits, int) or bits < 1:
        raise ValueError(f"bits must be a positive integer, not {bits!r}")
    return -(1 << (bits - 1)), (1 << (bits - 1)) - 1


def signed_bits_for(lo: int, hi: int) -> int:
    """Smallest two's-complement width that holds every integer in ``[lo, hi]``."""
    bits = 1
    while True:
        rlo, rhi = signed_range(bits)
        if rlo <= lo and hi <= rhi:
            return bits
        bits += 1


def round_shift(x, s: int):
    """Divide by ``2**s`` rounding half up: ``(x + 2**(s-1)) >> s``.

    ``s == 0`` returns ``x`` unchanged.  Works on Python ints and integer numpy
    arrays (int64 is used for arrays; callers keep values below 2**62).
    """
    if s < 0:
        raise ValueError(f"shift must be >= 0, not {s}")
    if s == 0:
        return x
    if isinstance(x, np.ndarray):
        x = x.astype(np.int64, copy=False)
    return (x + (1 << (s - 1))) >> s


def saturate(x, bits: int, report: "SaturationReport | None" = None, name: str = ""):
    """Clamp ``x`` to a ``bits``-bit signed range.

    When ``report`` is given, the number of clipped values is recorded under
    ``name`` so that tests can check which saturators fire.
    """
    lo, hi = signed_range(bits)
    if isinstance(x, np.ndarray):
        if report is not None:
            report.add(name, int(np.count_nonzero((x < lo) | (x > hi))), x.size)
        return np.clip(x, lo, hi)
    if report is not None:
        report.add(name, int(x < lo or x > hi), 1)
    return min(max(x, lo), hi)


class SaturationReport:
    """Counts, per named saturator, how many values it clipped and saw."""

    def __init__(self):
        self.clipped: dict[str, int] = {}
        self.seen: dict[str, int] = {}

    def add(self, name: str, clipped: int, seen: int):
        self.clipped[name] = self.clipped.get(name, 0) + clipped
        self.seen[name] = self.seen.get(name, 0) + seen

    def __repr__(self):
        return f"SaturationReport({self.clipped!r})"


@dataclass(frozen=True)
class Interval:
    """A closed integer interval ``[lo, hi]``, for proving signal ranges."""

    lo: int
    hi: int

    def __post_init__(self):
        if self.lo > self.hi:
            raise ValueError(f"empty interval [{self.lo}, {self.hi}]")

    @classmethod
    def of_bits(cls, bits: int) -> "Interval":
        return cls(*signed_range(bits))

    def __add__(self, other: "Interval") -> "Interval":
        return Interval(self.lo + other.lo, self.hi + other.hi)

    def __neg__(self) -> "Interval":
        return Interval(-self.hi, -self.lo)

    def __sub__(self, other: "Interval") -> "Interval":
        return self + (-other)

    def __mul__(self, other: "Interval") -> "Interval":
        c = [self.lo * other.lo, self.lo * other.hi, self.hi * other.lo, self.hi * other.hi]
        return Interval(min(c), max(c))

    def scale(self, k: int) -> "Interval":
        return Interval(min(self.lo * k, self.hi * k), max(self.lo * k, self.hi * k))

    def square(self) -> "Interval":
        """Range of ``x*x`` for ``x`` in this interval (never negative)."""
        hi = max(self.lo * self.lo, self.hi * self.hi)
        lo = 0 if self.lo <= 0 <= self.hi else min(self.lo * self.lo, self.hi * self.hi)
        return Interval(lo, hi)

    def dot(self, taps) -> "Interval":
        """Range of ``sum(t * x_i)`` over independent ``x_i`` in this interval."""
        out = Interval(0, 0)
        for t in taps:
            out = out + self.scale(int(t))
        return out

    def round_shift(self, s: int) -> "Interval":
        return Interval(round_shift(self.lo, s), round_shift(self.hi, s))

    def clamp_bits(self, bits: int) -> "Interval":
        lo, hi = signed_range(bits)
        return Interval(min(max(self.lo, lo), hi), max(min(self.hi, hi), lo))

    def fits(self, bits: int) -> bool:
        lo, hi = signed_range(bits)
        return lo <= self.lo and self.hi <= hi

    @property
    def bits(self) -> int:
        """Two's-complement width that holds the interval."""
        return signed_bits_for(self.lo, self.hi)
