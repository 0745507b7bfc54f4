"""A pipelined non-restoring divider producing the flow quotient, one per clock.

It computes exactly :func:`ridgeflow.golden.flow.ridge.divide_clamp`::

    q = min(floor(|n| * 2^(F+1) / d), 2^Q - 1)      (Q = quotient_bits)
    r = (q + 1) >> 1                                 (round the magnitude half up)
    out = n < 0 ? -min(r, -flow_min * 2^F) : min(r, flow_max * 2^F)
    out = 0 where d <= 0

and, as :func:`ridgeflow.golden.flow.ridge.clamp_hit`, whether the clamp limited
the result (``clamped``: ``d > 0`` and ``r`` above the bound of its sign).

Only the ``Q`` quotient bits that the clamp can produce are computed (11 for
the ``paper`` configuration: 4 integer bits, 6 fraction bits and one rounding
bit), one per pipeline stage, so the divider never needs the full quotient of
its 40-bit dividend.

Latency: ``Q + 2`` clock-enabled steps (one for |n|, the overflow test in the first stage,
``Q`` non-restoring stages, one for rounding, sign and clamp).  Throughput: one
division per enabled clock.  It is a clock-enable pipeline element, not a
stream: the owner advances it with ``ce`` and delays its own side data by
:attr:`latency` steps.

Resources: ``Q`` add/subtract stages as wide as the divisor (``d_bits``
carry-chain bits each, one LUT per bit: the choice between adding and
subtracting is folded into the operand, :func:`ridgeflow.hdl.arith.fixed.nonrestoring_step`),
one magnitude of the dividend's width, one compare of the divisor's, and per
stage ``2 * d_bits + Q + 2`` register bits.  A restoring divider needs a subtract-compare and a multiplexer per bit and
stage (about twice the LUTs); the quotient bits are the same.
"""

from amaranth.hdl import Cat, Const, Module, Mux, Signal, signed, unsigned
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.golden.fixedpoint import signed_bits_for

from ridgeflow.hdl.arith.fixed import add_with_carry, nonrestoring_step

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
    clamped : Out(1)
        With ``q``: the clamp limited it (0 where ``d <= 0``).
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
            "clamped": Out(1),
        })

    @property
    def latency(self) -> int:
        return self.quotient_bits + 2

    def elaborate(self, platform):
        m = Module()
        Q, F = self.quotient_bits, self.frac_bits
        d_mag_bits = self.d_bits - 1                  # d > 0 fits in d_bits - 1 bits
        p_bits = d_mag_bits + 1                       # partial remainder, in [-d, d)
        # The dividend M = |n| << (F+1) is split into its top part M >> Q, the first
        # partial remainder (< d unless the quotient overflows Q bits), and its low Q
        # bits, brought down one per stage.  The low bits shift out at the top of
        # ``work`` while the quotient bits shift in at the bottom: one Q-bit register.
        side_bits = d_mag_bits + 3
        neg_at = d_mag_bits

        # Stage 0: magnitude of the dividend (|n| = (n ^ s) + s, one carry chain whose
        # constant first operand leaves one LUT per bit), its sign, d > 0, and the part of
        # the overflow test that the first partial remainder cannot hold.
        neg_n = self.n < 0
        flip = self.n.as_unsigned() ^ neg_n.replicate(self.n_bits)
        mag = add_with_carry(Const(0, self.n_bits), flip, neg_n, self.n_bits)
        dividend = Cat(Const(0, F + 1), mag)
        top = dividend[Q:]
        den = self.d.as_unsigned()[:d_mag_bits]
        high = top[p_bits:].any() if len(top) > p_bits else Const(0, 1)
        part = Signal(signed(p_bits), name="part0")
        work = Signal(unsigned(Q), name="work0")
        side = Signal(unsigned(side_bits), name="side0")
        with m.If(self.ce):
            m.d.sync += [
                part.eq(top[:p_bits]),
                work.eq(dividend[:Q]),
                side.eq(Cat(den, neg_n, self.d > 0, high)),
            ]
        # Stages 1..Q: one non-restoring step per quotient bit, MSB first
        # (ridgeflow.hdl.arith.fixed.nonrestoring_step: one carry chain of p_bits, no multiplexer).
        for i in range(Q):
            new_part, q_bit = nonrestoring_step(part, work[-1], side[:d_mag_bits])
            n_part = Signal(signed(p_bits), name=f"part{i + 1}")
            n_work = Signal(unsigned(Q), name=f"work{i + 1}")
            n_side = Signal(unsigned(side_bits), name=f"side{i + 1}")
            with m.If(self.ce):
                m.d.sync += [
                    n_part.eq(new_part),
                    n_work.eq(Cat(q_bit, work[:Q - 1])),
                    n_side.eq(side),
                ]
            if i == 0:
                # The overflow test, M >= d << Q, is (M >> Q) >= d: completed here from
                # registers (a compare behind stage 0's carry chain maps badly).
                ovf = side[neg_at + 2] | (part.as_unsigned() >= side[:d_mag_bits])
                with m.If(self.ce):
                    m.d.sync += n_side[neg_at + 2].eq(ovf)
            part, work, side = n_part, n_work, n_side
        q = work
        neg, ok, ovf = side[neg_at], side[neg_at + 1], side[neg_at + 2]
        # Final stage: saturate, round half up, sign, clamp, with one carry chain deep:
        # the rounded magnitude r = (qs + 1) >> 1 and its negation -r = (-qs) >> 1
        # (floor division: -((q + 1) >> 1) == (-q) >> 1 for every q >= 0) are formed side
        # by side, and the clamp tests r > m as qs > 2 m (a compare with a constant).
        qs = Mux(ovf, Const((1 << Q) - 1, Q), q)
        r = (qs + 1) >> 1
        neg_r = (-qs) >> 1
        over_hi, over_lo = qs > 2 * self.hi_mag, qs > 2 * self.lo_mag
        pos = Mux(over_hi, self.hi_mag, r)
        negv = Mux(over_lo, -self.lo_mag, neg_r)
        with m.If(self.ce):
            m.d.sync += [self.q.eq(Mux(~ok, 0, Mux(neg, negv, pos))),
                         self.clamped.eq(ok & Mux(neg, over_lo, over_hi))]
        return m
