"""Many burst channels onto one AXI4 master port.

:class:`AXI4Arbiter` serves ``readers`` read channels
(:class:`~ridgeflow.hdl.memory.burst_reader.BurstReader`) and ``writers`` write channels
(:class:`~ridgeflow.hdl.memory.burst_writer.BurstWriter`) on one full AXI4 port:

- AR: round robin among the channels that request, chosen one clock ahead
  (a registered pick, computed both for the slot taken and not taken and
  selected late), one request per clock into a register (``ARVALID`` and the
  payload are registered); a channel's request, once valid, must stay valid
  until taken (the stream rule, as :class:`~ridgeflow.hdl.memory.burst_reader.BurstReader`
  and :class:`~ridgeflow.hdl.stream.skid_buffer.SkidBuffer` keep it), so
  a pick is taken without looking at its ``valid`` again; read channel
  ``k`` sends ``ARID = k``; the R beats come out on ``r`` tagged with their
  channel, ``RID`` (``RREADY`` is always high: the readers reserve FIFO room
  for every burst they request, in :class:`~ridgeflow.hdl.memory.shared_fifos.SharedFIFOs`,
  so read data is never held, and bursts of different IDs may come back in
  any order or interleaved).
- AW/W: round robin among the write channels with a burst ready; the winner's
  AW goes into a register, and its W beats follow on W (from the same cycle,
  as AXI allows) until ``WLAST``; the next AW is granted in the cycle of
  that ``WLAST``, so bursts follow back to back.  Write channel ``k`` sends
  ``AWID = k``; ``BREADY`` is always high, each B goes to the channel of its
  ``BID``.
- Constant fields: ``AxBURST`` INCR, ``AxSIZE`` full width, ``AxCACHE``
  0b0011, ``AxPROT``/``AxLOCK``/``AxQOS`` 0.

``error`` is sticky: a response other than OKAY, or an ``RID``/``BID`` that
belongs to no channel.
"""

from amaranth.hdl import Cat, Module, Mux, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.memory.axi4 import (AXI4Signature, BURST_INCR, CACHE_NORMAL_BUFFERABLE, RESP_OKAY, axsize,
                   burst_layout, write_beat_layout)
from ridgeflow.hdl.memory.shared_fifos import tagged_layout

__all__ = ["AXI4Arbiter", "round_robin"]


def round_robin(m, requests, last, grant, any_):
    """Drive ``grant`` (index) and ``any_`` from ``requests``, priority after ``last``."""
    n = len(requests)
    m.d.comb += any_.eq(Cat(*requests).any())
    if n == 1:
        m.d.comb += grant.eq(0)
        return
    with m.Switch(last):
        for previous in range(n):
            with m.Case(previous):
                order = [(previous + 1 + j) % n for j in range(n)]
                # The first in ``order`` that requests wins: assign in reverse.
                for k in reversed(order):
                    with m.If(requests[k]):
                        m.d.comb += grant.eq(k)


class AXI4Arbiter(wiring.Component):
    """Round-robin arbiter of read and write burst channels onto one AXI4 port.

    Parameters
    ----------
    readers, writers : int
        Number of read / write channels (at least 1; at most ``2 ** id_width``).
    addr_width, data_width, id_width : int
        Of the AXI4 port.

    Members
    -------
    ar : In(stream.Signature(burst_layout(addr_width))).array(readers)
    r : Out(stream.Signature(tagged_layout(readers, data_width), always_ready=True))
        Read data beats and their channel (``RID``); beats of an unknown ID are
        not passed (they set ``error``).
    aw : In(stream.Signature(burst_layout(addr_width))).array(writers)
    w : In(stream.Signature(write_beat_layout(data_width))).array(writers)
    b : Out(1).array(writers)
        A pulse per write response of that channel.
    axi : Out(AXI4Signature(...))
    error : Out(1)
        Sticky, cleared by ``clear``.
    clear : In(1)
    """

    def __init__(self, *, readers, writers, addr_width, data_width, id_width):
        sig = AXI4Signature(addr_width=addr_width, data_width=data_width, id_width=id_width)
        for name, n in (("readers", readers), ("writers", writers)):
            if not isinstance(n, int) or not 1 <= n <= 2 ** id_width:
                raise ValueError(f"{name} must be an integer in [1, 2 ** id_width = "
                                 f"{2 ** id_width}], not {n!r}")
        self.readers, self.writers = readers, writers
        self.addr_width, self.data_width, self.id_width = addr_width, data_width, id_width
        super().__init__({
            "ar": In(stream.Signature(burst_layout(addr_width))).array(readers),
            "r": Out(stream.Signature(tagged_layout(readers, data_width), always_ready=True)),
            "aw": In(stream.Signature(burst_layout(addr_width))).array(writers),
            "w": In(stream.Signature(write_beat_layout(data_width))).array(writers),
            "b": Out(1).array(writers),
            "axi": Out(sig),
            "error": Out(1),
            "clear": In(1),
        })

    def elaborate(self, platform):
        m = Module()
        axi = self.axi
        size = axsize(self.data_width)
        m.d.comb += [
            axi.arsize.eq(size), axi.arburst.eq(BURST_INCR), axi.arcache.eq(CACHE_NORMAL_BUFFERABLE),
            axi.arprot.eq(0), axi.arlock.eq(0), axi.arqos.eq(0),
            axi.awsize.eq(size), axi.awburst.eq(BURST_INCR), axi.awcache.eq(CACHE_NORMAL_BUFFERABLE),
            axi.awprot.eq(0), axi.awlock.eq(0), axi.awqos.eq(0),
            axi.rready.eq(1), axi.bready.eq(1),
        ]
        bad = Signal()

        # AR: a registered slot, refilled when empty or taken, from a registered pick:
        # the round robin chooses a clock ahead (``ar_pick``), so that the slot's
        # payload multiplexer has a registered select (with the choice in front of it,
        # synthesis flattens both into wide multiplexers for every address bit).  The
        # pick is taken if its channel still requests; the next pick leaves out the
        # channel taken in this clock, so requests of different channels go out on
        # consecutive clocks.
        n = self.readers
        ar_last = Signal(range(n))
        ar_pick = Signal(range(n))
        ar_pick_ok = Signal()
        ar_free = Signal()                                 # the slot is empty or taken
        ar_take = Signal()
        # The pick's channel still requests: it requested when picked, was not
        # taken then, and a request stays valid until taken (the stream rule).
        m.d.comb += [ar_free.eq(~axi.arvalid | axi.arready),
                     ar_take.eq(ar_free & ar_pick_ok)]
        with m.If(ar_free):
            m.d.sync += axi.arvalid.eq(ar_take)
        with m.If(ar_take):
            m.d.sync += [ar_last.eq(ar_pick), axi.arid.eq(ar_pick)]
        with m.Switch(ar_pick):
            for k in range(n):
                with m.Case(k):
                    m.d.comb += self.ar[k].ready.eq(ar_take)
                    with m.If(ar_take):
                        m.d.sync += [axi.araddr.eq(self.ar[k].payload.addr),
                                     axi.arlen.eq(self.ar[k].payload.len)]
        # The next pick both ways, from registers (the requests, the last grant,
        # the pick), selected by ar_take.
        pick_kept, pick_taken = Signal(range(n)), Signal(range(n))
        any_kept, any_taken = Signal(), Signal()
        round_robin(m, [p.valid for p in self.ar], ar_last, pick_kept, any_kept)
        round_robin(m, [p.valid & (ar_pick != k) for k, p in enumerate(self.ar)],
                    ar_pick, pick_taken, any_taken)
        m.d.sync += [ar_pick.eq(Mux(ar_take, pick_taken, pick_kept)),
                     ar_pick_ok.eq(Mux(ar_take, any_taken, any_kept))]
        # R: by RID; always ready.
        m.d.comb += [self.r.valid.eq(axi.rvalid & (axi.rid < n)),
                     self.r.payload.channel.eq(axi.rid),
                     self.r.payload.data.eq(axi.rdata)]
        with m.If(axi.rvalid & ((axi.rresp != RESP_OKAY) | (axi.rid >= n))):
            m.d.comb += bad.eq(1)

        # AW/W: grant a burst, then pass its W beats until WLAST.
        nw = self.writers
        aw_last = Signal(range(nw))
        aw_grant = Signal(range(nw))
        aw_any = Signal()
        round_robin(m, [p.valid for p in self.aw], aw_last, aw_grant, aw_any)
        w_busy = Signal()
        w_sel = Signal(range(nw))
        with m.Switch(w_sel):
            for k in range(nw):
                with m.Case(k):
                    m.d.comb += [
                        axi.wvalid.eq(w_busy & self.w[k].valid),
                        axi.wdata.eq(self.w[k].payload.data),
                        axi.wstrb.eq(self.w[k].payload.strb),
                        axi.wlast.eq(self.w[k].payload.last),
                        self.w[k].ready.eq(w_busy & axi.wready),
                    ]
        w_done = axi.wvalid & axi.wready & axi.wlast
        with m.If(w_done):
            m.d.sync += w_busy.eq(0)
        with m.If((~axi.awvalid | axi.awready) & (~w_busy | w_done)):
            m.d.sync += axi.awvalid.eq(aw_any)
            with m.If(aw_any):
                m.d.sync += [aw_last.eq(aw_grant), w_sel.eq(aw_grant), w_busy.eq(1)]
            with m.Switch(aw_grant):
                for k in range(nw):
                    with m.Case(k):
                        m.d.comb += self.aw[k].ready.eq(aw_any)
                        with m.If(aw_any):
                            m.d.sync += [axi.awaddr.eq(self.aw[k].payload.addr),
                                         axi.awlen.eq(self.aw[k].payload.len),
                                         axi.awid.eq(k)]
        with m.Elif(axi.awready):
            m.d.sync += axi.awvalid.eq(0)
        # B: by BID; always ready.
        for k in range(nw):
            m.d.comb += self.b[k].eq(axi.bvalid & (axi.bid == k))
        with m.If(axi.bvalid & ((axi.bresp != RESP_OKAY) | (axi.bid >= nw))):
            m.d.comb += bad.eq(1)

        with m.If(self.clear):
            m.d.sync += self.error.eq(0)
        with m.Elif(bad):
            m.d.sync += self.error.eq(1)
        return m
