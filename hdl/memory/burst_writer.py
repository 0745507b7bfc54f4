"""A write channel: a run of beats written by bursts from a write buffer.

:class:`BurstWriter` writes the data beats (``data``, byte enables ``strb``)
of its write buffer -- a region of :class:`~ridgeflow.hdl.memory.shared_fifos.SharedFIFOs`
that the producer fills, telling the writer each beat (``pushed``, and
``pushed_last`` with the run's final beat) -- to consecutive addresses from
the run's start address: a full burst of ``burst_beats`` beats as soon as
that many beats wait in the buffer, and, after the run's final beat, the
rest as one shorter burst (its strobes, e.g. a partial final beat, as
given).  Bursts follow each other at multiples of the burst size from
a burst-aligned start, so none crosses a boundary of its own size (nor a 4 KB
boundary, when the burst is at most 4 KB).

``complete`` pulses once when the whole run is in memory: its final burst
issued and the write responses (B) of all its bursts received.  Only then is
the data guaranteed visible to reads (AXI4 orders a read after a write only
through the write response).

The AW request and the W beats go to an arbiter
(:class:`~ridgeflow.hdl.memory.axi_arbiter.WriteArbiter`), which grants a burst's AW and then
passes exactly that burst's W beats; this writer presents W beats only for a
granted burst and counts ``WLAST`` itself.

Throughput: as the buffer delivers (two beats in three clocks from the
frame stores' two-stage :class:`~ridgeflow.hdl.memory.shared_fifos.SharedFIFOs`), the W
beats of a granted burst follow at that rate.
"""

from amaranth.hdl import Module, Mux, Signal, unsigned
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.memory.axi4 import burst_layout, write_beat_layout

__all__ = ["BurstWriter"]


class BurstWriter(wiring.Component):
    """Write runs of beats by bursts from a write buffer of at least one burst.

    Parameters
    ----------
    data_width : int
    addr_width : int
    burst_beats : int
        Beats of a full burst (a power of two, 1..256).
    fifo_beats : int
        Write buffer depth in beats, at least one burst (the producer stops
        when the buffer is full, so ``pending`` never exceeds it).

    Members
    -------
    start : In(1)
        Begin a run at ``addr`` (a pulse; only between runs: before the first
        beat, after ``complete``).
    addr : In(addr_width)
        Byte address of the run's first beat, burst-aligned.
    pushed : In(1)
        A beat entered the write buffer this clock.
    pushed_last : In(1)
        ... and it is the run's final beat.
    beats : In(stream.Signature(unsigned(data_width + data_width // 8)))
        The write buffer's output: ``data`` then ``strb`` of each beat.
    aw : Out(stream.Signature(burst_layout(addr_width)))
    w : Out(stream.Signature(write_beat_layout(data_width)))
        The W beats of the granted burst, ``last`` = ``WLAST``.
    b : In(1)
        One write response for this writer (a pulse per B transfer).
    complete : Out(1)
        One-cycle pulse: the run is written and acknowledged.
    outstanding : Out(range(1024))
        Bursts issued and not yet acknowledged (at most 1023: then the next AW waits).
    """

    def __init__(self, *, data_width, addr_width, burst_beats, fifo_beats):
        if not isinstance(burst_beats, int) or not 1 <= burst_beats <= 256 \
                or burst_beats & (burst_beats - 1):
            raise ValueError(f"burst_beats must be a power of two in [1, 256], not {burst_beats!r}")
        if not isinstance(fifo_beats, int) or fifo_beats < burst_beats:
            raise ValueError(f"fifo_beats must be an integer of at least burst_beats "
                             f"({burst_beats}), not {fifo_beats!r}")
        self.data_width, self.addr_width = data_width, addr_width
        self.burst_beats, self.fifo_beats = burst_beats, fifo_beats
        # Bursts in flight without a write response, at most (then AW waits).
        self._max_out = 1023
        super().__init__({
            "start": In(1),
            "addr": In(addr_width),
            "pushed": In(1),
            "pushed_last": In(1),
            "beats": In(stream.Signature(unsigned(data_width + data_width // 8))),
            "aw": Out(stream.Signature(burst_layout(addr_width))),
            "w": Out(stream.Signature(write_beat_layout(data_width))),
            "b": In(1),
            "complete": Out(1),
            "outstanding": Out(range(self._max_out + 1)),
        })

    def elaborate(self, platform):
        m = Module()
        B = self.burst_beats
        DW, DB = self.data_width, self.data_width // 8
        burst_bytes = B * DB

        pushed = self.pushed

        # Beats in the buffer not yet claimed by an AW; the run's final beat
        # is among them ("flush"): then the rest goes out as a short burst.
        pending = Signal(range(self.fifo_beats + 1))
        flush = Signal()
        closing = Signal()              # the final burst is issued; wait for the Bs
        cursor = Signal(self.addr_width)
        length = Signal(range(B + 1))
        m.d.comb += length.eq(Mux(pending >= B, B, pending))

        # W side: one granted burst at a time.
        w_active = Signal()
        w_left = Signal(range(B + 1))   # beats of the granted burst still to send

        m.d.comb += [
            self.w.valid.eq(w_active & self.beats.valid),
            self.w.payload.data.eq(self.beats.payload[:DW]),
            self.w.payload.strb.eq(self.beats.payload[DW:]),
            self.w.payload.last.eq(w_left == 1),
            self.beats.ready.eq(w_active & self.w.ready),
        ]
        w_end = self.w.valid & self.w.ready & self.w.payload.last
        with m.If(self.w.valid & self.w.ready):
            m.d.sync += w_left.eq(w_left - 1)
            with m.If(w_end):
                m.d.sync += w_active.eq(0)

        # The next AW may be granted in the cycle of the current burst's WLAST.
        m.d.comb += [
            self.aw.valid.eq((~w_active | w_end) & (self.outstanding != self._max_out) &
                             ((pending >= B) | (flush & (pending != 0)))),
            self.aw.payload.addr.eq(cursor),
            self.aw.payload.len.eq(length - 1),
        ]
        granted = self.aw.valid & self.aw.ready
        m.d.sync += pending.eq(pending - Mux(granted, length, 0) + pushed)
        with m.If(pushed & self.pushed_last):
            m.d.sync += flush.eq(1)
        with m.If(granted):
            m.d.sync += [cursor.eq(cursor + burst_bytes), w_active.eq(1), w_left.eq(length)]
            with m.If(flush & (pending == length)):
                m.d.sync += [flush.eq(0), closing.eq(1)]

        m.d.sync += self.outstanding.eq(self.outstanding + granted - self.b)
        m.d.comb += self.complete.eq(closing & (self.outstanding == 0) & ~w_active)
        with m.If(self.complete):
            m.d.sync += closing.eq(0)

        with m.If(self.start):
            m.d.sync += cursor.eq(self.addr)
        return m
