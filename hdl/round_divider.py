"""Sequential signed division rounded half up: the hardware of :func:`golden.obstacle.round_div`."""

from amaranth.hdl import Module, Mux, Signal, signed, unsigned
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["RoundDivider"]


class RoundDivider(wiring.Component):
    """``sign(n) * floor((2|n| + d) / (2d))`` for ``d > 0``, clamped; one bit per clock.

    This is :func:`golden.obstacle.round_div` (magnitude rounded half up, then
    the sign), with a quotient that needs more than ``qbits`` bits clamped to
    ``2**max_qbits - 1``: a caller that saturates the result to a
    ``qbits``-bit signed integer gets exactly ``saturate(round_div(n, d),
    qbits)``, because every clamped quotient is at least ``2**(qbits-1)``.  ``qbits`` is a run-time input, so one
    divider serves divisions of different widths.

    A restoring divider on magnitudes: ``N = 2|n| + d`` is divided by ``2d``;
    the first clock checks ``N >= 2d * 2**qbits`` (the clamp), then one clock
    per quotient bit, most significant first.

    Latency: ``qbits + 2`` clocks from ``start`` to ``done`` (a one-clock
    pulse with ``q`` valid; ``q`` holds until the next ``start``).
    Throughput: one division at a time (``busy`` is high while it runs;
    ``start`` is ignored then).  ``d = 0`` is the caller's to avoid (the
    result is then all ones).

    Parameters
    ----------
    n_bits : int
        Width of the signed dividend ``n``.
    d_bits : int
        Width of the unsigned divisor ``d``.
    max_qbits : int
        Largest ``qbits``.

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

    def __init__(self, n_bits, d_bits, max_qbits):
        for name, v in (("n_bits", n_bits), ("d_bits", d_bits), ("max_qbits", max_qbits)):
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ValueError(f"{name} must be a positive integer, not {v!r}")
        self.n_bits, self.d_bits, self.max_qbits = n_bits, d_bits, max_qbits
        super().__init__({
            "start": In(1), "n": In(signed(n_bits)), "d": In(unsigned(d_bits)),
            "qbits": In(range(max_qbits + 1)),
            "busy": Out(1), "done": Out(1), "q": Out(signed(max_qbits + 1)),
        })

    def elaborate(self, platform):
        m = Module()
        nb, db, qb = self.n_bits, self.d_bits, self.max_qbits
        rem = Signal(unsigned(max(nb + 1, db) + 1))  # 2|n| + d
        dsh = Signal(unsigned(db + 1 + qb))           # 2d << bit
        quo = Signal(unsigned(qb))
        neg = Signal()
        step = Signal(range(qb + 1))
        checking = Signal()
        mag = Mux(self.n[-1], -self.n, self.n)
        m.d.sync += self.done.eq(0)
        with m.If(~self.busy):
            with m.If(self.start):
                m.d.sync += [
                    rem.eq((mag << 1) + self.d),
                    dsh.eq((self.d << 1) << self.qbits),
                    neg.eq(self.n[-1]), quo.eq(0), step.eq(self.qbits),
                    checking.eq(1), self.busy.eq(1),
                ]
        with m.Elif(checking):
            m.d.sync += [checking.eq(0), dsh.eq(dsh >> 1)]
            with m.If(rem >= dsh):                     # the quotient needs more than qbits bits
                m.d.sync += [quo.eq(-1), step.eq(0)]
            with m.If((rem >= dsh) | (step == 0)):
                m.d.sync += [self.busy.eq(0), self.done.eq(1)]
        with m.Else():
            m.d.sync += [dsh.eq(dsh >> 1), step.eq(step - 1)]
            take = rem >= dsh
            with m.If(take):
                m.d.sync += rem.eq(rem - dsh)
            m.d.sync += quo.eq((quo << 1) | take)
            with m.If(step == 1):
                m.d.sync += [self.busy.eq(0), self.done.eq(1)]
        m.d.comb += self.q.eq(Mux(neg, -quo, quo))
        return m
