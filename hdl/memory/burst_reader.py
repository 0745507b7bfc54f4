"""A read channel's requests: a run of beats fetched by bursts, with credits.

:class:`BurstReader` requests ``beats`` consecutive data beats starting at a
burst-aligned byte address, as bursts of ``burst_beats`` beats (the last one
shorter when ``beats`` is not a multiple).  The data goes into the channel's
prefetch FIFO, a region of :class:`~ridgeflow.hdl.memory.shared_fifos.SharedFIFOs`
of ``fifo_beats`` beats; the consumer takes the beats from there and tells
the reader each one (``pop``).  Bursts are requested only while the FIFO has
room for a whole burst besides what is already requested and not yet popped
(credit flow control): the data of every outstanding burst has a place, so
the read data channel is never held (``RREADY`` = 1), and the number of
outstanding bursts is bounded: at most ``fifo_beats // burst_beats``.

The requests go to an arbiter (:class:`~ridgeflow.hdl.memory.axi_arbiter.AXI4Arbiter`), which
gives every reader its own AXI ID; the read data is routed by ``RID``, and
bursts of one ID return in order (AXI4), so the FIFO receives the run in order.

A reader keeps up to ``fifo_beats - burst_beats`` beats requested ahead of
the consumer, which covers a round trip (request, memory latency, data) of
that many beats at one beat per clock, proportionally more at lower
consumption rates.

Timing: ``ar.valid`` and ``busy`` are gates on flip-flops (the "bursts
left" and "credit for a burst" flags, kept beside their counters), so the
arbiter's choice starts at registers.  Latency: a burst is requested the
clock after ``start`` at the earliest; a ``pop`` frees its credit for the
next clock's request.
"""

from amaranth.hdl import Module, Mux, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.memory.axi4 import burst_layout

__all__ = ["BurstReader"]


class BurstReader(wiring.Component):
    """Request runs of beats by bursts, within the credits of a FIFO of ``fifo_beats``.

    Parameters
    ----------
    data_width : int
        Bits per beat (a power of two, at least 8).
    addr_width : int
    burst_beats : int
        Beats of a full burst (a power of two, 1..256).
    fifo_beats : int
        FIFO depth in beats, a multiple of ``burst_beats``, at least one burst.
    max_beats : int
        Longest run.

    Members
    -------
    start : In(1)
        Begin a run (a one-cycle pulse, only while not ``busy``): ``addr`` and
        ``beats`` are taken in that cycle.
    addr : In(addr_width)
        Byte address of the run's first beat; a multiple of the burst size
        (``burst_beats * data_width // 8``), so that no burst crosses a boundary
        of its own size (and none a 4 KB boundary, when the burst is at most 4 KB).
    beats : In(range(max_beats + 1))
    busy : Out(1)
        Bursts of the run are still to be requested.
    ar : Out(stream.Signature(burst_layout(addr_width)))
        Burst requests: byte address and ``AxLEN``.
    pop : In(1)
        The consumer took one beat of this channel from the FIFO this clock.
    """

    def __init__(self, *, data_width, addr_width, burst_beats, fifo_beats, max_beats):
        if not isinstance(burst_beats, int) or not 1 <= burst_beats <= 256 \
                or burst_beats & (burst_beats - 1):
            raise ValueError(f"burst_beats must be a power of two in [1, 256], not {burst_beats!r}")
        if not isinstance(fifo_beats, int) or fifo_beats < burst_beats \
                or fifo_beats % burst_beats:
            raise ValueError(f"fifo_beats must be a positive multiple of burst_beats "
                             f"({burst_beats}), not {fifo_beats!r}")
        if not isinstance(max_beats, int) or max_beats < 1:
            raise ValueError(f"max_beats must be a positive integer, not {max_beats!r}")
        self.data_width, self.addr_width = data_width, addr_width
        self.burst_beats, self.fifo_beats, self.max_beats = burst_beats, fifo_beats, max_beats
        super().__init__({
            "start": In(1),
            "addr": In(addr_width),
            "beats": In(range(max_beats + 1)),
            "busy": Out(1),
            "ar": Out(stream.Signature(burst_layout(addr_width))),
            "pop": In(1),
        })

    def elaborate(self, platform):
        m = Module()
        B = self.burst_beats
        burst_bytes = B * self.data_width // 8

        remaining = Signal(range(self.max_beats + 1))
        cursor = Signal(self.addr_width)
        # Beats requested and not yet taken from the FIFO (in flight + stored).
        reserved = Signal(range(self.fifo_beats + 1))
        length = Signal(range(B + 1))
        # remaining != 0 and reserved <= fifo_beats - B as flags, set from the
        # registers' old values beside them: ar.valid is a gate on two
        # flip-flops (the arbiter's choice starts there).
        busy = Signal()
        credit = Signal(init=1)
        m.d.comb += [
            length.eq(Mux(remaining >= B, B, remaining)),
            self.busy.eq(busy),
            self.ar.valid.eq(busy & credit),
            self.ar.payload.addr.eq(cursor),
            self.ar.payload.len.eq(length - 1),
        ]
        issued = self.ar.valid & self.ar.ready
        # reserved after this clock for each of (issued, pop), each compared
        # ahead of the two late selects.
        after = {}
        for i in (0, 1):
            for p in (0, 1):
                v = Signal.like(reserved, name=f"reserved_{i}{p}")
                m.d.comb += v.eq(reserved + (length if i else 0) - p)
                after[i, p] = v <= self.fifo_beats - B
        m.d.sync += [
            reserved.eq(reserved + Mux(issued, length, 0) - self.pop),
            credit.eq(Mux(issued, Mux(self.pop, after[1, 1], after[1, 0]),
                          Mux(self.pop, after[0, 1], after[0, 0]))),
        ]
        with m.If(self.start):
            m.d.sync += [cursor.eq(self.addr), remaining.eq(self.beats),
                         busy.eq(self.beats != 0)]
        with m.Elif(issued):
            m.d.sync += [cursor.eq(cursor + burst_bytes), remaining.eq(remaining - length),
                         busy.eq(remaining > B)]
        return m
