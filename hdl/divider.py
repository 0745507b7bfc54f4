"""A pipelined restoring divider producing the flow quotient, one per clock.

It computes exactly :func:`golden.ridge.divide_clamp`::

    q = min(floor(|n| * 2^(F+1) / d), 2^Q - 1)      (Q = quotient_bits)
    r = (q + 1) >> 1                                 (round the magnitude half up)
    out = n < 0 ? -min(r, -flow_min * 2^F) : min(r, flow_max * 2^F)
    out = 0 where d <= 0

Only the ``Q`` quotient bits that the clamp can produce are computed (11 for
the ``paper`` configuration: 4 integer bits, 6 fraction bits and one rounding
bit), one per pipeline stage, so the divider never needs the full quotient of
its 40-bit dividend.

Latency: ``Q + 2`` clock-enabled steps (one for |n| and the overflow test,
``Q`` restoring stages, one for rounding, sign and clamp).  Throughput: one
division per enabled clock.  It is a clock-enable pipeline element, not a
stream: the owner advances it with ``ce`` and delays its own side data by
:attr:`latency` steps.

Resources: ``Q + 1`` subtract-compare stages as wide as the dividend.
"""

from amaranth.hdl import Cat, Const, Module, Mux, Signal, signed, unsigned
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from golden.fixedpoint import signed_bits_for

__all__ = ["FlowDivider"]


class FlowDivider(wiring.Component):
    """Pipelined, clamped, rounded ``n / d`` for the flow solution.

    Parameters
    ----------
    n_bits, d_bits : int
        Widths of the signed numerator and denominator.
    frac_bits : int
        Fraction bits F of the result.
    quotient_bits : int
        Q: unsigned quotient bits computed (F + 1 fraction bits included).
    flow_min, flow_max : int
        Clamp range of the result in integer pixels (``flow_min < 0 < flow_max``).

    Members
    -------
    ce : In(1)
        Advance the pipeline.
    n : In(signed(n_bits))
    d : In(signed(d_bits))
    q : Out(signed(out_bits))
        The result, :attr:`latency` enabled steps after ``n``, ``d``.
    """

    def __init__(self, n_bits, d_bits, frac_bits, quotient_bits, flow_min, flow_max):
        for name, v in (("n_bits", n_bits), ("d_bits", d_bits),
                        ("quotient_bits", quotient_bits)):
            if not isinstance(v, int) or v < 2:
                raise ValueError(f"{name} must be an integer >= 2, not {v!r}")
        if not isinstance(frac_bits, int) or frac_bits < 0:
            raise ValueError(f"frac_bits must be a non-negative integer, not {frac_bits!r}")
        if not (flow_min < 0 < flow_max):
            raise ValueError(f"clamp range must contain 0, not [{flow_min}, {flow_max}]")
        lo, hi = (-flow_min) << frac_bits, flow_max << frac_bits
        if max(lo, hi) > ((1 << quotient_bits) - 1 + 1) >> 1:
            raise ValueError(f"quotient_bits={quotient_bits} cannot reach the clamp "
                             f"{max(lo, hi)} at {frac_bits} fraction bits")
        self.n_bits, self.d_bits = n_bits, d_bits
        self.frac_bits, self.quotient_bits = frac_bits, quotient_bits
        self.lo_mag, self.hi_mag = lo, hi
        self.out_bits = signed_bits_for(-lo, hi)
        super().__init__({
            "ce": In(1),
            "n": In(signed(n_bits)),
            "d": In(signed(d_bits)),
            "q": Out(signed(self.out_bits)),
        })

    @property
    def latency(self) -> int:
        return self.quotient_bits + 2

    def elaborate(self, platform):
        m = Module()
        Q, F = self.quotient_bits, self.frac_bits
        m_bits = self.n_bits + F + 1                  # |n| << (F+1), unsigned
        d_mag_bits = self.d_bits - 1

        # The quotient bits and what every stage passes on unchanged travel in one word,
        # side = {q, den, neg, ok, ovf} (q in the low bits): one register per stage
        # next to the remainder, not five.
        side_bits = Q + d_mag_bits + 3
        den_at, neg_at = Q, Q + d_mag_bits

        # Stage 0: magnitude of the dividend, sign, d > 0, overflow test.
        rem = Signal(unsigned(m_bits), name="rem0")
        side = Signal(unsigned(side_bits), name="side0")
        mag = Mux(self.n < 0, -self.n, self.n).as_unsigned()
        dividend = mag << (F + 1)
        with m.If(self.ce):
            m.d.sync += [
                rem.eq(dividend),
                side.eq(Cat(Const(0, Q), self.d[:d_mag_bits], self.n < 0, self.d > 0,
                            dividend >= (self.d.as_unsigned()[:d_mag_bits] << Q))),
            ]
        # Stages 1..Q: one restoring step per quotient bit, MSB first.
        for i in reversed(range(Q)):
            n_rem = Signal(unsigned(m_bits), name=f"rem{Q - i}")
            n_side = Signal(unsigned(side_bits), name=f"side{Q - i}")
            shifted = side[den_at:den_at + d_mag_bits] << i
            take = rem >= shifted
            with m.If(self.ce):
                m.d.sync += [
                    n_rem.eq(Mux(take, rem - shifted, rem)),
                    n_side.eq(side | (take << i)),          # quotient bit i
                ]
            rem, side = n_rem, n_side
        q = side[:Q]
        neg, ok, ovf = side[neg_at], side[neg_at + 1], side[neg_at + 2]
        # Final stage: saturate, round half up, sign, clamp.
        qs = Mux(ovf, Const((1 << Q) - 1, Q), q)
        r = (qs + 1) >> 1
        pos = Mux(r > self.hi_mag, self.hi_mag, r)
        negv = Mux(r > self.lo_mag, self.lo_mag, r)
        with m.If(self.ce):
            m.d.sync += self.q.eq(Mux(~ok, 0, Mux(neg, -negv, pos)))
        return m
