"""Seeded, per-cycle stall patterns shared by every simulation backend.

A run with ``--stall P --seed N`` makes the same decisions on every backend
(Amaranth's simulator, Verilator, cocotb): at clock cycle ``c`` (counted from
0 at the first cycle of the run)

- the source inserts a gap (``valid`` low although a pixel is waiting) when
  ``uniform(N, SOURCE, c) < P``;
- the sink holds ``ready`` low when ``uniform(N, SINK, c) < P``.

``uniform(seed, stream, c)`` is ``splitmix64(splitmix64(seed) ^ (stream << 56) ^ c)``
taken as a 53-bit fraction in [0, 1), where ``splitmix64`` is Vigna's
finaliser (the C++ harness has the same function, ``sim/harness/verilator/stall.h``).
"""

from __future__ import annotations

__all__ = ["SOURCE", "SINK", "splitmix64", "uniform", "StallPattern"]

SOURCE = 0
SINK = 1
_MASK = (1 << 64) - 1


def splitmix64(x: int) -> int:
    x = (x + 0x9E3779B97F4A7C15) & _MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK
    return x ^ (x >> 31)


def uniform(seed: int, stream: int, cycle: int) -> float:
    """The pattern's number in [0, 1) for ``stream`` at ``cycle``."""
    x = splitmix64(splitmix64(seed & _MASK) ^ ((stream & 0xFF) << 56) ^ (cycle & _MASK))
    return (x >> 11) / float(1 << 53)


class StallPattern:
    """``gap(c)`` / ``hold(c)``: the source's and the sink's decision at cycle c."""

    def __init__(self, p_in: float = 0.0, p_out: float = 0.0, seed: int = 0):
        for name, p in (("input stall probability", p_in), ("output stall probability", p_out)):
            if not 0.0 <= p < 1.0:
                raise ValueError(f"{name} must be in [0, 1), not {p}")
        self.p_in, self.p_out, self.seed = p_in, p_out, seed
        self._s = splitmix64(seed & _MASK)

    def _u(self, stream, c):
        x = splitmix64(self._s ^ (stream << 56) ^ c)
        return (x >> 11) / float(1 << 53)

    def gap(self, c: int) -> bool:
        return self.p_in > 0.0 and self._u(SOURCE, c) < self.p_in

    def hold(self, c: int) -> bool:
        return self.p_out > 0.0 and self._u(SINK, c) < self.p_out
