"""An AXI4 slave memory for Amaranth's simulator, with protocol checks.

:class:`AxiMemoryModel` answers an :class:`~ridgeflow.hdl.memory.axi4.AXI4Signature` master
port (the DUT's member, e.g. ``dut.axi``) from a ``bytearray``, as an async
testbench that runs in the background::

    mem = AxiMemoryModel(dut.axi, size=1 << 20, read_latency=32, stall=0.2, seed=3)
    sim.add_testbench(mem.run, background=True)

Timing (cycle ``c`` counted from 0, the first cycle of the run):

- a read burst accepted at the clock edge that ends cycle ``c`` (``ARVALID``
  and ``ARREADY`` high in cycle ``c``) presents its first R beat at the
  earliest in cycle ``c + 1 + read_latency``, then one beat per cycle;
- its data is taken from the memory at acceptance (``c``); a write's data
  goes into the memory when its B response is first presented, at the
  earliest ``c + 1 + write_latency`` after its ``WLAST`` transfer in cycle
  ``c``; so a read sees a write only if it is issued after the write's B
  arrived, the weakest ordering AXI4 gives (a master that reads too early
  gets old data, and a test that compares data catches it);
- at most ``max_outstanding`` read bursts (accepted, not fully returned) and
  ``max_outstanding_writes`` write bursts (AW accepted, B not yet taken) at
  a time: ``ARREADY``/``AWREADY`` are low while at the limit;
- ``WREADY`` is high only while an accepted AW waits for data (a slave may
  wait for the AW; W before AW waits);
- bursts return in order, or with ``reorder=True`` in any order between
  different IDs, beats of different IDs interleaved (in order within an ID);
- ``stall`` is the probability that ``ARREADY``/``AWREADY``/``WREADY`` are low
  in a cycle, and that a new R beat or B response is held back in a cycle.

Random decisions come from ``uniform(seed, stream, cycle)`` of
:mod:`ridgeflow.sim.harness.stall` (streams 16..22), the same function the C++ twin
``sim/harness/verilator/axi_memory.h`` uses, so both make identical decisions cycle
for cycle given the same master behaviour.

Checked (an :exc:`AxiProtocolError` stops the simulation): ``AxBURST`` INCR
(FIXED/WRAP unsupported), ``AxSIZE`` the full bus width, addresses aligned to
the bus width and inside the memory, no burst crossing a 4 KB boundary,
``AxVALID``/``WVALID`` held with a stable payload until ``READY``, ``WLAST``
on exactly the last beat of each burst (``AxLEN + 1`` beats).
"""

from __future__ import annotations

import numpy as np
from amaranth.hdl import Cat

from ridgeflow.sim.harness.stall import splitmix64

__all__ = ["AxiMemoryModel", "AxiProtocolError", "STREAMS"]

_MASK = (1 << 64) - 1
#: Random streams of :func:`ridgeflow.sim.harness.stall.uniform` used by the model.
STREAMS = {"ar": 16, "aw": 17, "w": 18, "r": 19, "b": 20, "r_pick": 21, "b_pick": 22}
PAGE = 4096


class AxiProtocolError(AssertionError):
    """The master broke an AXI4 rule (or asked for what the model does not support)."""


class _Burst:
    __slots__ = ("id", "addr", "len", "beat", "ready", "data", "strb", "order")

    def __init__(self, id_, addr, len_, ready, order):
        self.id, self.addr, self.len, self.ready, self.order = id_, addr, len_, ready, order
        self.beat = 0
        self.data = []
        self.strb = []


class AxiMemoryModel:
    """AXI4 slave memory with latency, concurrency limits, random stalls and checks.

    Parameters
    ----------
    axi : interface of :class:`~ridgeflow.hdl.memory.axi4.AXI4Signature`
        The master port (its ``*ready``/``r*``/``b*`` inputs are driven).
    size : int
        Memory bytes (from address 0).
    read_latency : int
        Extra cycles before a read burst's first beat (0: the cycle after AR).
    write_latency : int or None
        Extra cycles from ``WLAST`` to the B response (default: ``read_latency``).
    max_outstanding : int
        Read bursts in flight at most.
    max_outstanding_writes : int or None
        Write bursts in flight at most (default: ``max_outstanding``).
    stall : float
        Probability of a ready stall / a held-back R beat or B response per cycle.
    reorder : bool
        Return bursts of different IDs in random order, interleaved.
    seed : int
    fill : int or "random"
        Initial contents: a byte value, or random bytes from ``seed``.

    Attributes
    ----------
    mem : bytearray
    stats : dict
        ``cycles``, ``ar``, ``aw`` (bursts), ``r_beats``, ``w_beats``,
        ``max_reads``, ``max_writes`` (peak outstanding bursts), ``min_addr`` (the
        lowest burst address, ``size`` before the first burst).
    """

    def __init__(self, axi, size, *, read_latency=32, write_latency=None, max_outstanding=8,
                 max_outstanding_writes=None, stall=0.0, reorder=False, seed=0, fill=0):
        self.axi = axi
        self.data_bytes = len(axi.rdata) // 8
        if self.data_bytes * 8 != len(axi.rdata) or self.data_bytes & (self.data_bytes - 1):
            raise ValueError(f"data width {len(axi.rdata)} is not a power-of-two number of bytes")
        self.size = size
        self.read_latency = read_latency
        self.write_latency = read_latency if write_latency is None else write_latency
        self.max_reads = max_outstanding
        self.max_writes = max_outstanding if max_outstanding_writes is None \
            else max_outstanding_writes
        if not 0.0 <= stall < 1.0:
            raise ValueError(f"stall must be in [0, 1), not {stall}")
        self.stall, self.reorder, self.seed = stall, reorder, seed
        if fill == "random":
            self.mem = bytearray(np.random.default_rng([seed, 99]).integers(
                0, 256, size, dtype=np.uint8).tobytes())
        else:
            self.mem = bytearray([fill]) * size
        self._s = splitmix64(seed & _MASK)
        self.stats = {"cycles": 0, "ar": 0, "aw": 0, "r_beats": 0, "w_beats": 0,
                      "max_reads": 0, "max_writes": 0, "min_addr": size}

    # -- memory access for tests ------------------------------------------------------------
    def read(self, addr, n):
        return bytes(self.mem[addr:addr + n])

    def write(self, addr, data):
        self.mem[addr:addr + len(data)] = data

    # -- internals ---------------------------------------------------------------------------
    def _u(self, stream, cycle):
        x = splitmix64(self._s ^ (stream << 56) ^ (cycle & _MASK))
        return (x >> 11) / float(1 << 53)

    def _stalled(self, name, cycle):
        return self.stall > 0.0 and self._u(STREAMS[name], cycle) < self.stall

    def _check_burst(self, kind, cycle, addr, len_, size, burst):
        where = f"{kind} burst at cycle {cycle} (addr {addr:#x}, len {len_})"
        if burst != 1:
            raise AxiProtocolError(f"{where}: {kind}BURST {burst} is not INCR (1)")
        if (1 << size) != self.data_bytes:
            raise AxiProtocolError(f"{where}: {kind}SIZE {size} is not the bus width "
                                   f"({self.data_bytes} bytes)")
        if addr % self.data_bytes:
            raise AxiProtocolError(f"{where}: address not aligned to {self.data_bytes} bytes")
        nbytes = (len_ + 1) * self.data_bytes
        if addr % PAGE + nbytes > PAGE:
            raise AxiProtocolError(f"{where}: crosses a 4 KB boundary "
                                   f"({addr % PAGE} + {nbytes} > 4096)")
        if addr + nbytes > self.size:
            raise AxiProtocolError(f"{where}: beyond the memory ({self.size} bytes)")

    def _pick(self, queue, cycle, name):
        """The burst to serve next: the oldest ready, or (reorder) a random per-ID head."""
        if not queue:
            return None
        if not self.reorder:
            head = queue[0]
            return head if head.ready <= cycle else None
        heads, seen = [], set()
        for b in queue:
            if b.id not in seen:
                seen.add(b.id)
                if b.ready <= cycle:
                    heads.append(b)
        if not heads:
            return None
        if len(heads) == 1:
            return heads[0]
        return heads[int(self._u(STREAMS[name], cycle) * len(heads))]

    async def run(self, ctx):
        """The testbench coroutine (add with ``background=True``)."""
        axi, DB = self.axi, self.data_bytes
        sampled = (axi.arvalid, axi.araddr, axi.arlen, axi.arsize, axi.arburst, axi.arid,
                   axi.awvalid, axi.awaddr, axi.awlen, axi.awsize, axi.awburst, axi.awid,
                   axi.wvalid, axi.wdata, axi.wstrb, axi.wlast, axi.rready, axi.bready)
        reads = []          # accepted read bursts, in order
        awq = []            # accepted AWs waiting for (more) W data
        bq = []             # bursts whose data is in, waiting for their B
        writes_out = 0      # AW accepted, B not yet taken
        r_cur = b_cur = None
        ar_hold = aw_hold = w_hold = None
        order = 0
        out = {}
        stats = self.stats
        slave_sigs = [("arready", axi.arready), ("awready", axi.awready), ("wready", axi.wready),
                      ("rvalid", axi.rvalid), ("rlast", axi.rlast), ("rresp", axi.rresp),
                      ("rid", axi.rid), ("bvalid", axi.bvalid), ("bresp", axi.bresp),
                      ("bid", axi.bid), ("rdata", axi.rdata)]
        slave = Cat(*(sig for _, sig in slave_sigs))
        fields, shift = [], 0
        for name, sig in slave_sigs:
            fields.append((name, shift))
            shift += len(sig)
        out_word = [-1]

        def drive(cycle):
            nonlocal r_cur, b_cur
            v = {
                "arready": int(len(reads) < self.max_reads and not self._stalled("ar", cycle)),
                "awready": int(writes_out < self.max_writes and not self._stalled("aw", cycle)),
                "wready": int(bool(awq) and not self._stalled("w", cycle)),
            }
            if r_cur is None and not self._stalled("r", cycle):
                r_cur = self._pick(reads, cycle, "r_pick")
            if r_cur is not None:
                a = r_cur.beat
                v.update(rvalid=1, rid=r_cur.id, rresp=0, rlast=int(a == r_cur.len),
                         rdata=r_cur.data[a])
            else:
                v["rvalid"] = 0
            if b_cur is None and not self._stalled("b", cycle):
                b_cur = self._pick(bq, cycle, "b_pick")
                if b_cur is not None:          # the write becomes visible
                    mem = self.mem
                    for k, (data, strb) in enumerate(zip(b_cur.data, b_cur.strb)):
                        base = b_cur.addr + k * DB
                        raw = data.to_bytes(DB, "little")
                        if strb == (1 << DB) - 1:
                            mem[base:base + DB] = raw
                        else:
                            for j in range(DB):
                                if strb >> j & 1:
                                    mem[base + j] = raw[j]
            if b_cur is not None:
                v.update(bvalid=1, bid=b_cur.id, bresp=0)
            else:
                v["bvalid"] = 0
            # One packed assignment per cycle (each ``ctx.set`` settles the design).
            word = 0
            for name, shift in fields:
                word |= v.get(name, out.get(name, 0)) << shift
            out.update(v)
            if word != out_word[0]:
                ctx.set(slave, word)
                out_word[0] = word

        cycle = 0
        drive(0)
        while True:
            (_, _, arvalid, araddr, arlen, arsize, arburst, arid,
             awvalid, awaddr, awlen, awsize, awburst, awid,
             wvalid, wdata, wstrb, wlast, rready, bready) = await ctx.tick().sample(*sampled)
            # Valid held, payload stable until ready.
            if ar_hold is not None and (not arvalid or (araddr, arlen, arsize, arburst, arid)
                                        != ar_hold):
                raise AxiProtocolError(f"AR changed or dropped before ARREADY at cycle {cycle}")
            if aw_hold is not None and (not awvalid or (awaddr, awlen, awsize, awburst, awid)
                                        != aw_hold):
                raise AxiProtocolError(f"AW changed or dropped before AWREADY at cycle {cycle}")
            if w_hold is not None and (not wvalid or (wdata, wstrb, wlast) != w_hold):
                raise AxiProtocolError(f"W changed or dropped before WREADY at cycle {cycle}")
            ar_hold = (araddr, arlen, arsize, arburst, arid) \
                if arvalid and not out["arready"] else None
            aw_hold = (awaddr, awlen, awsize, awburst, awid) \
                if awvalid and not out["awready"] else None
            w_hold = (wdata, wstrb, wlast) if wvalid and not out["wready"] else None

            if arvalid and out["arready"]:
                self._check_burst("AR", cycle, araddr, arlen, arsize, arburst)
                b = _Burst(arid, araddr, arlen, cycle + 1 + self.read_latency, order)
                order += 1
                mem = self.mem
                b.data = [int.from_bytes(mem[araddr + k * DB:araddr + (k + 1) * DB], "little")
                          for k in range(arlen + 1)]
                reads.append(b)
                stats["ar"] += 1
                stats["min_addr"] = min(stats["min_addr"], araddr)
                stats["max_reads"] = max(stats["max_reads"], len(reads))
            if awvalid and out["awready"]:
                self._check_burst("AW", cycle, awaddr, awlen, awsize, awburst)
                awq.append(_Burst(awid, awaddr, awlen, 0, order))
                order += 1
                writes_out += 1
                stats["aw"] += 1
                stats["min_addr"] = min(stats["min_addr"], awaddr)
                stats["max_writes"] = max(stats["max_writes"], writes_out)
            if wvalid and out["wready"]:
                b = awq[0]
                is_last = b.beat == b.len
                if bool(wlast) != is_last:
                    raise AxiProtocolError(
                        f"WLAST {int(wlast)} on beat {b.beat} of a {b.len + 1}-beat burst "
                        f"(addr {b.addr:#x}) at cycle {cycle}")
                b.data.append(wdata)
                b.strb.append(wstrb)
                b.beat += 1
                stats["w_beats"] += 1
                if is_last:
                    awq.pop(0)
                    b.ready = cycle + 1 + self.write_latency
                    bq.append(b)
            if out["rvalid"] and rready:
                stats["r_beats"] += 1
                if r_cur.beat == r_cur.len:
                    reads.remove(r_cur)
                else:
                    r_cur.beat += 1
                r_cur = None
            if out["bvalid"] and bready:
                bq.remove(b_cur)
                writes_out -= 1
                b_cur = None
            cycle += 1
            stats["cycles"] = cycle
            drive(cycle)
