"""AXI4Arbiter against a reference of its contract, with gaps and AXI back-pressure.

:func:`arbiter_reference` gives, for the channels' requests and the memory's responses,
what the port must carry: each read channel's bursts with ``ARID`` = its index, in its
order; each write channel's bursts with ``AWID`` = its index, in its order, and the W
beats of the bursts in the order their AWs went out (no interleaving), ``WLAST`` on each
burst's final beat; the R beats routed to their ``RID``'s channel (an unknown ID is
dropped), one ``b`` pulse per B of a known ``BID``; ``error`` once a response is not
OKAY or names no channel.  The bench checks the AXI rules (a VALID stays up, its payload
unchanged, until READY) and, with every channel requesting and the port always ready, the
round robin's order: one burst a clock, channels in turn.
"""

import numpy as np
import pytest
from amaranth.sim import Simulator

from ridgeflow.hdl.memory.axi4 import BURST_INCR, CACHE_NORMAL_BUFFERABLE
from ridgeflow.hdl.memory.axi_arbiter import AXI4Arbiter
from ridgeflow.sim.harness.pysim_stream import stream_source

ADDR_WIDTH, DATA_WIDTH, ID_WIDTH = 16, 32, 2


def arbiter_reference(reads, writes, r_beats, b_resps, readers, writers):
    """``{"ar": {id: [(addr, len)]}, "aw": {id: [(addr, len)]}, "w": [...] (as a function
    of the AW order, see :func:`w_in_aw_order`), "r": [(channel, data)], "b": [channel],
    "error": bool}``."""
    return {
        "ar": {k: list(reads[k]) for k in range(readers)},
        "aw": {k: [(a, len(beats) - 1) for a, beats in writes[k]] for k in range(writers)},
        "r": [(rid, d) for rid, d, _ in r_beats if rid < readers],
        "b": [bid for bid, _ in b_resps if bid < writers],
        "error": any(resp != 0 or rid >= readers for rid, _, resp in r_beats)
        or any(resp != 0 or bid >= writers for bid, resp in b_resps),
    }


def w_in_aw_order(aw_ids, writes):
    """The W beats ``(data, strb, last)`` of the bursts in the order of ``aw_ids``."""
    nxt = {k: 0 for k in writes}
    out = []
    for k in aw_ids:
        _, beats = writes[k][nxt[k]]
        nxt[k] += 1
        out += [(d, s, int(i == len(beats) - 1)) for i, (d, s) in enumerate(beats)]
    return out


def rtl_axi_arbiter(reads, writes, r_beats, b_resps, readers, writers, stall, seed):
    """What the arbiter put on the port and its channels, as plain data (the keys of
    :func:`arbiter_reference`, ``"ar"`` and ``"aw"`` as ``[(id, addr, len)]`` in port
    order, ``"w"`` in port order), plus ``"violations"`` of the AXI rules and
    ``"ar_clocks"``, the clock of each AR transfer."""
    dut = AXI4Arbiter(readers=readers, writers=writers, addr_width=ADDR_WIDTH,
                      data_width=DATA_WIDTH, id_width=ID_WIDTH)
    axi = dut.axi
    rng = np.random.default_rng([seed, 0])
    got = {"ar": [], "aw": [], "w": [], "r": [], "b": [], "error": False, "violations": [],
           "ar_clocks": []}
    n_ar = sum(len(v) for v in reads.values())
    n_aw = sum(len(v) for v in writes.values())
    n_w = sum(len(b) for v in writes.values() for _, b in v)

    def source(stream, payloads, k):
        async def run(ctx):
            await stream_source(ctx, stream, payloads, np.random.default_rng([seed, k]), stall)
        return run

    async def port(ctx):
        held = {}
        # R beats and B responses interleaved at random, each in its own order
        kinds = rng.permutation(["r"] * len(r_beats) + ["b"] * len(b_resps))
        queues = {"r": list(r_beats), "b": list(b_resps)}
        responses = [(k, queues[k].pop(0)) for k in kinds]
        cycle = 0
        while (len(got["ar"]) < n_ar or len(got["aw"]) < n_aw or len(got["w"]) < n_w
               or responses) and cycle < 100 * (n_ar + n_w + len(responses) + 10):
            cycle += 1
            ready = {ch: int(rng.random() >= stall) for ch in ("ar", "aw", "w")}
            ctx.set(axi.arready, ready["ar"])
            ctx.set(axi.awready, ready["aw"])
            ctx.set(axi.wready, ready["w"])
            send = responses and rng.random() >= stall
            kind = responses[0][0] if send else None
            ctx.set(axi.rvalid, int(kind == "r"))
            ctx.set(axi.bvalid, int(kind == "b"))
            if kind == "r":
                rid, d, resp = responses.pop(0)[1]
                ctx.set(axi.rid, rid)
                ctx.set(axi.rdata, d)
                ctx.set(axi.rresp, resp)
                ctx.set(axi.rlast, 1)
            elif kind == "b":
                bid, resp = responses.pop(0)[1]
                ctx.set(axi.bid, bid)
                ctx.set(axi.bresp, resp)
            now = {
                "ar": (ctx.get(axi.arvalid), ctx.get(axi.arid), ctx.get(axi.araddr),
                       ctx.get(axi.arlen)),
                "aw": (ctx.get(axi.awvalid), ctx.get(axi.awid), ctx.get(axi.awaddr),
                       ctx.get(axi.awlen)),
                "w": (ctx.get(axi.wvalid), ctx.get(axi.wdata), ctx.get(axi.wstrb),
                      ctx.get(axi.wlast)),
            }
            for ch, (valid, *payload) in now.items():
                if ch in held and (not valid or tuple(payload) != held[ch]):
                    got["violations"].append(f"clock {cycle}: {ch} changed before READY")
                held.pop(ch, None)
                if valid and ready[ch]:
                    got[ch].append(tuple(payload))
                    if ch == "ar":
                        got["ar_clocks"].append(cycle)
                elif valid:
                    held[ch] = tuple(payload)
            if ctx.get(dut.r.valid):
                got["r"].append((ctx.get(dut.r.payload.channel), ctx.get(dut.r.payload.data)))
            got["b"] += [k for k in range(writers) if ctx.get(dut.b[k])]
            for k in range(readers):
                if ctx.get(dut.ar[k].ready) and not ctx.get(dut.ar[k].valid):
                    got["violations"].append(f"clock {cycle}: ar[{k}] taken without a request")
            if (ctx.get(axi.arsize), ctx.get(axi.arburst), ctx.get(axi.arcache),
                    ctx.get(axi.awsize), ctx.get(axi.awburst), ctx.get(axi.awcache),
                    ctx.get(axi.rready), ctx.get(axi.bready)) != (2, BURST_INCR,
                                                                  CACHE_NORMAL_BUFFERABLE, 2,
                                                                  BURST_INCR,
                                                                  CACHE_NORMAL_BUFFERABLE, 1, 1):
                got["violations"].append(f"clock {cycle}: a constant field is wrong")
            await ctx.tick()
            ctx.set(axi.rvalid, 0)
            ctx.set(axi.bvalid, 0)
        await ctx.tick()
        got["error"] = bool(ctx.get(dut.error))

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    for k in range(readers):
        sim.add_testbench(source(dut.ar[k], [{"addr": a, "len": n} for a, n in reads[k]],
                                 10 + k), background=True)
    for k in range(writers):
        sim.add_testbench(source(dut.aw[k], [{"addr": a, "len": len(b) - 1}
                                             for a, b in writes[k]], 20 + k), background=True)
        sim.add_testbench(source(dut.w[k], [{"data": d, "strb": s, "last": int(i == len(b) - 1)}
                                            for _, b in writes[k] for i, (d, s) in enumerate(b)],
                                 30 + k), background=True)
    sim.add_testbench(port)
    sim.run()
    return got


def traffic(readers, writers, bursts, seed, bad_ids=False, bad_resp=False):
    """Random requests of every channel and responses for the port to give back."""
    rng = np.random.default_rng(seed)
    reads = {k: [(int(rng.integers(0, 1 << ADDR_WIDTH)) & ~0x3F, int(rng.integers(0, 16)))
                 for _ in range(bursts)] for k in range(readers)}
    writes = {k: [(int(rng.integers(0, 1 << ADDR_WIDTH)) & ~0x3F,
                   [(int(rng.integers(0, 1 << DATA_WIDTH)), int(rng.integers(0, 16)))
                    for _ in range(int(rng.integers(1, 5)))]) for _ in range(bursts)]
              for k in range(writers)}
    ids_r = readers + (1 if bad_ids else 0)
    ids_b = writers + (1 if bad_ids else 0)
    r_beats = [(int(rng.integers(0, ids_r)), int(rng.integers(0, 1 << DATA_WIDTH)), 0)
               for _ in range(12)]
    b_resps = [(int(rng.integers(0, ids_b)), 0) for _ in range(6)]
    if bad_resp:
        r_beats[5] = (r_beats[5][0] % readers, r_beats[5][1], 2)     # SLVERR
    return reads, writes, r_beats, b_resps


CASES = {
    # name: (readers, writers, bursts per channel, bad IDs, a bad response)
    "one_of_each": (1, 1, 4, False, False),
    "three_readers_two_writers": (3, 2, 4, False, False),
    "four_of_each": (4, 4, 3, False, False),
    "unknown_ids": (2, 3, 2, True, False),
    "slave_error": (3, 1, 2, False, True),
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("stall", [0.0, 0.3, 0.6])
def test_axi_arbiter_matches_reference(case, stall):
    readers, writers, bursts, bad_ids, bad_resp = CASES[case]
    reads, writes, r_beats, b_resps = traffic(readers, writers, bursts, len(case), bad_ids,
                                              bad_resp)
    ref = arbiter_reference(reads, writes, r_beats, b_resps, readers, writers)
    got = rtl_axi_arbiter(reads, writes, r_beats, b_resps, readers, writers, stall, seed=3)
    assert got["violations"] == []
    assert {k: [(a, n) for i, a, n in got["ar"] if i == k] for k in range(readers)} == ref["ar"]
    assert {k: [(a, n) for i, a, n in got["aw"] if i == k] for k in range(writers)} == ref["aw"]
    assert got["w"] == w_in_aw_order([i for i, _, _ in got["aw"]], writes)
    assert (got["r"], got["b"], got["error"]) == (ref["r"], ref["b"], ref["error"])
    assert ref["error"] == (bad_ids or bad_resp)


@pytest.mark.parametrize("readers,writers", [(1, 1), (3, 2), (4, 3)])
def test_round_robin_takes_turns_one_burst_a_clock(readers, writers):
    """Every channel requesting, the port always ready: AR bursts of different channels
    go out on consecutive clocks, channels in turn (one channel alone: every other clock,
    the pick leaves out the channel just taken); AW grants also take turns."""
    reads, writes, _, _ = traffic(readers, writers, 4, seed=1)
    writes = {k: [(a, beats[:1]) for a, beats in v] for k, v in writes.items()}
    got = rtl_axi_arbiter(reads, writes, [], [], readers, writers, 0.0, seed=1)
    assert got["violations"] == []
    ar, aw = [i for i, _, _ in got["ar"]], [i for i, _, _ in got["aw"]]
    assert ar == [(ar[0] + k) % readers for k in range(4 * readers)]
    assert aw == [(aw[0] + k) % writers for k in range(4 * writers)]
    clocks = got["ar_clocks"]
    step = 1 if readers > 1 else 2
    assert clocks == list(range(clocks[0], clocks[0] + 4 * readers * step, step))


def test_error_is_sticky_until_clear():
    dut = AXI4Arbiter(readers=2, writers=1, addr_width=ADDR_WIDTH, data_width=DATA_WIDTH,
                      id_width=ID_WIDTH)
    seen = []

    async def bench(ctx):
        ctx.set(dut.axi.rvalid, 1)
        ctx.set(dut.axi.rid, 3)                       # no such reader
        await ctx.tick()
        ctx.set(dut.axi.rvalid, 0)
        for _ in range(3):
            await ctx.tick()
            seen.append(ctx.get(dut.error))
        ctx.set(dut.clear, 1)
        await ctx.tick()
        ctx.set(dut.clear, 0)
        seen.append(ctx.get(dut.error))
        ctx.set(dut.axi.bvalid, 1)
        ctx.set(dut.axi.bresp, 3)                     # DECERR
        await ctx.tick()
        ctx.set(dut.axi.bvalid, 0)
        seen.append(ctx.get(dut.error))

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    assert seen == [1, 1, 1, 0, 1]


@pytest.mark.parametrize("kwargs,message", [
    (dict(readers=0, writers=1), r"^readers must be an integer in \[1, 2 \*\* id_width = 4\], not 0$"),
    (dict(readers=1, writers=5), r"^writers must be an integer in \[1, 2 \*\* id_width = 4\], not 5$"),
])
def test_parameters_are_checked(kwargs, message):
    with pytest.raises(ValueError, match=message):
        AXI4Arbiter(addr_width=ADDR_WIDTH, data_width=DATA_WIDTH, id_width=ID_WIDTH, **kwargs)
