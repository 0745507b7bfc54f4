"""Sequential signed division rounded half up: the hardware of :func:`ridgeflow.golden.obstacle.model.round_div`."""

from amaranth.hdl import Array, Cat, Const, Module, Mux, Signal, signed, unsigned
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.arith.fixed import add_with_carry, nonrestoring_step

__all__ = ["RoundDivider"]


class RoundDivider(wiring.Component):
    """``sign(n) * floor((2|n| + d) / (2d))`` for ``d > 0``, clamped; one bit per clock.

    This is :func:`ridgeflow.golden.obstacle.model.round_div` (magnitude rounded half up, then
    the sign), with a quotient that needs more than ``qbits`` bits clamped to
    ``2**max_qbits - 1``: a caller that saturates the result to a
    ``qbits``-bit signed integer gets exactly ``saturate(round_div(n, d),
    qbits)``, because every clamped quotient is at least ``2**(qbits-1)``.  ``qbits`` is a run-time input, so one
    divider serves divisions of different widths.

    A non-restoring long division on magnitudes: ``N = 2|n| + d`` is divided
    by ``D = 2d``.  The first clock latches the operands, the next forms
    ``N`` (``|n| = (n ^ s) + s`` folded into the same carry chain); the next
    loads the partial remainder with ``N >> qbits``; then one clock per
    quotient bit (the first also checks the clamp, ``N >> qbits >= D``, and
    ends the division there if it holds) brings down the next
    bit of ``N`` and subtracts ``D`` (or adds it back, where the partial
    remainder is negative): the quotient bits of a restoring division, one
    carry chain of ``d_bits + 3`` and no multiplexer per step.

    Latency: ``max(qbits, 1) + 3`` clocks from ``start`` to ``done`` (a one-clock
    pulse with ``q`` valid; ``q`` holds until the next ``start``).
    Throughput: one division at a time (``busy`` is high while it runs;
    ``start`` is ignored then).  ``d = 0`` is the caller's to avoid (the
    result is then the clamp).

    Parameters
    ----------
    n_bits : int
        Width of the signed dividend ``n``.
    d_bits : int
        Width of the unsigned divisor ``d``.
    max_qbits : int
        Largest ``qbits``.
    qbits_values : sequence of int, optional
        The only ``qbits`` the caller will ask for.  With them the two
        operand shifts by ``qbits`` are multiplexers among that many constant
        shifts (about 2 LUTs per bit for up to 4 values) instead of barrel
        shifters (the obstacle solver's restoring divider in the sensor's
        synthesis hierarchy on Virtex-4: 1,503 -> 1,185 LUTs); any other
        ``qbits`` then gives an unspecified result.  Default: every value 0..max_qbits.

    Members
    -------
    start : In(1)
    n : In(signed(n_bits))
    d : In(unsigned(d_bits))
    qbits : In(range(max_qbits + 1))
        Sampled with ``start``.
    busy, done : Out(1)
    q : Out(signed(max_qbits + 1))
    """

    def __init__(self, n_bits, d_bits, max_qbits, qbits_values=None):
        for name, v in (("n_bits", n_bits), ("d_bits", d_bits), ("max_qbits", max_qbits)):
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ValueError(f"{name} must be a positive integer, not {v!r}")
        if qbits_values is not None:
            qbits_values = tuple(qbits_values)
            bad = [v for v in qbits_values
                   if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v <= max_qbits]
            if not qbits_values or bad:
                raise ValueError(f"qbits_values must be integers in 0..{max_qbits}, "
                                 f"not {qbits_values!r}")
            qbits_values = tuple(sorted(set(qbits_values)))
        self.n_bits, self.d_bits, self.max_qbits = n_bits, d_bits, max_qbits
        self.qbits_values = qbits_values
        super().__init__({
            "start": In(1), "n": In(signed(n_bits)), "d": In(unsigned(d_bits)),
            "qbits": In(range(max_qbits + 1)),
            "busy": Out(1), "done": Out(1), "q": Out(signed(max_qbits + 1)),
        })

    def elaborate(self, platform):
        m = Module()
        nb, db, qb = self.n_bits, self.d_bits, self.max_qbits
        npw = max(nb + 1, db) + 1                     # N = 2|n| + d
        n_in = Signal(signed(nb))
        d_in = Signal(unsigned(db))
        q_in = Signal(range(qb + 1))
        big = Signal(unsigned(npw))                   # N
        p_bits = db + 2                               # partial remainder, in [-D, D)
        rem = Signal(signed(p_bits))
        # N's low qbits bits at the top, shifting out while the quotient bits shift in
        # at the bottom (the bits below them are zeros and end up at the top).
        work = Signal(unsigned(qb))
        neg = Signal()
        high = Signal()                               # N >> qbits has bits above D's
        first = Signal()                              # the loop's first clock
        step = Signal(range(qb + 1))
        phase = Signal(range(3))                      # 0 N, 1 load, 2 loop
        D = Cat(Const(0, 1), d_in)                    # 2d
        values = self.qbits_values
        if values is None:
            def by_qbits(value):                     # value >> qbits: a barrel shifter
                return value >> q_in
        else:
            sel = Signal(range(len(values)))
            for i, v in enumerate(values):
                with m.If(~self.busy & self.start & (self.qbits == v)):
                    m.d.sync += sel.eq(i)

            def by_qbits(value):                     # one of len(values) constant shifts
                return Array([value >> v for v in values])[sel]
        m.d.sync += self.done.eq(0)
        with m.If(~self.busy):
            with m.If(self.start):
                m.d.sync += [n_in.eq(self.n), d_in.eq(self.d), q_in.eq(self.qbits),
                             phase.eq(0), self.busy.eq(1)]
        with m.Elif(phase == 0):
            # N = 2|n| + d in one carry chain: |n| = (n ^ s) + s, so N = d + (2 (n ^ s) + s)
            # + s, the last s the carry in (the Cat trick), d first (one LUT per bit).
            sign = n_in[-1]
            twice = Cat(sign, n_in.as_unsigned() ^ sign.replicate(nb))
            m.d.sync += [big.eq(add_with_carry(d_in, twice, sign, npw)), neg.eq(sign),
                         phase.eq(1)]
        with m.Elif(phase == 1):
            hi = by_qbits(big)
            m.d.sync += [rem.eq(hi[:db + 1]), work.eq(by_qbits(big << qb)[:qb]),
                         high.eq(hi[db + 1:].any() if npw > db + 1 else 0),
                         step.eq(q_in), first.eq(1), phase.eq(2)]
        with m.Elif(first & (high | (rem.as_unsigned() >= D))):
            # The clamp test, N >> qbits >= D, from registers (behind the shift
            # multiplexer it took about 500 LUTs): the quotient needs more than qbits bits.
            m.d.sync += [work.eq(-1), first.eq(0), self.busy.eq(0), self.done.eq(1)]
        with m.Elif(step == 0):                        # qbits = 0, no clamp: quotient 0
            m.d.sync += [first.eq(0), self.busy.eq(0), self.done.eq(1)]
        with m.Else():
            # One non-restoring step on the next bit of N (ridgeflow.hdl.arith.fixed.nonrestoring_step).
            new_rem, q_bit = nonrestoring_step(rem, work[-1], D)
            m.d.sync += [rem.eq(new_rem), first.eq(0),
                         work.eq(Cat(q_bit, work[:-1])), step.eq(step - 1)]
            with m.If(step == 1):
                m.d.sync += [self.busy.eq(0), self.done.eq(1)]
        m.d.comb += self.q.eq(Mux(neg, -work, work))
        return m
