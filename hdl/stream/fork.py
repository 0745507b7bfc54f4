"""Send each transfer of one stream to several consumers."""

from amaranth.hdl import Cat, Module, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

__all__ = ["StreamFork"]


class StreamFork(wiring.Component):
    """One input stream, ``n`` output streams, every payload to each of them.

    An eager fork: each output takes the payload as soon as it is ready and
    remembers (one flag per output) that it has it; the input transfer
    completes when every output has taken it.  No output's ``valid`` depends
    on another output's ``ready`` combinationally, and the outputs may accept
    in any order.  Latency: 0 clocks (combinational).  Throughput: one
    transfer per clock when every output is ready.

    Parameters
    ----------
    payload_shape : shape-like
    n : int
        Number of outputs, >= 1.

    Members
    -------
    i : In(stream.Signature(payload_shape))
    o0 .. o{n-1} : Out(stream.Signature(payload_shape))
    """

    def __init__(self, payload_shape, n=2):
        if not isinstance(n, int) or n < 1:
            raise ValueError(f"a fork needs at least one output, not {n!r}")
        self.n = n
        members = {"i": In(stream.Signature(payload_shape))}
        members.update({f"o{k}": Out(stream.Signature(payload_shape)) for k in range(n)})
        super().__init__(members)

    def outputs(self):
        return [getattr(self, f"o{k}") for k in range(self.n)]

    def elaborate(self, platform):
        m = Module()
        outs = self.outputs()
        done = Signal(self.n)
        taken = Cat(*(done[k] | outs[k].ready for k in range(self.n)))
        m.d.comb += self.i.ready.eq(taken.all())
        for k, o in enumerate(outs):
            m.d.comb += [o.valid.eq(self.i.valid & ~done[k]), o.payload.eq(self.i.payload)]
        with m.If(self.i.valid):
            with m.If(self.i.ready):
                m.d.sync += done.eq(0)
            with m.Else():
                m.d.sync += done.eq(done | Cat(*(o.ready for o in outs)))
        return m
