"""The external-memory frame stores (AXI4) against the numpy store model.

``rtl_stores`` runs :class:`ridgeflow.hdl.memory.axi_frame_store.ExternalFrameStores` in
Amaranth's simulator with :class:`ridgeflow.sim.harness.axi_memory_model.AxiMemoryModel` as the
memory and returns plain data; ``ref_store`` is
:func:`ridgeflow.golden.flow.frame_store.lockstep_words`.  Every stored lane whose frame was written
(frame ``n - k >= 0``) must equal the reference; lanes of the first frames
that read never-written slots hold whatever the memory held (random here).

``python tests/hdl/memory/test_axi_frame_store.py`` prints the small-frame throughput
table of the module docstring (Amaranth's simulator, a few minutes);
``... --verilator`` the 640x480 one (the exported Verilog with the C++ memory).
"""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from amaranth.hdl import Cat, Module, Shape, Signal, Value, unsigned
from amaranth.sim import Simulator

from ridgeflow.hdl.memory.axi4 import AXI4Signature
from ridgeflow.hdl.memory.axi_frame_store import ExternalFrameStores, slot_bytes
from ridgeflow.hdl.obstacle.spatial_majority import majority_layout
from ridgeflow.sim.harness.axi_memory_model import AxiMemoryModel, AxiProtocolError
from ridgeflow.golden.flow.frame_store import lockstep_words

RAW_BITS, DER_BITS = 8, 24
#: The C++ of the tests below: test_axi_memory.cpp (unit test of axi_memory.h) and
#: axi_stores_bench.cpp (the stores' exported Verilog with the C++ memory).
CPP_DIR = Path(__file__).resolve().parent / "cpp"


# --- harness -------------------------------------------------------------------------------

def ref_store(frames, depth, bits):
    return lockstep_words([np.asarray(f, np.uint64) for f in frames], depth, bits)


def rtl_stores(raw_frames, der_frames, *, data_width=64, latency=0, mem_stall=0.0,
               pix_stall=0.0, reorder=False, seed=0, vblank=0, couple=None, fill="random",
               max_outstanding=8, record=None, timeout=None, base=0, **params):
    """Stream ``raw_frames`` and ``der_frames`` through the two stores at once.

    ``vblank``: idle cycles after each input frame.  ``couple``: emulate DER
    between the stores with a lag of that many pixels (the derivative
    source sends pixel j only once the raw output has given pixel j + lag, or
    the whole frame; the raw output waits while DER, lag + 8 pixels, would be
    full), as in the sensor; otherwise both sources run independently.  ``base``: the
    run-time base address input (the memory model then spans ``base`` rounded down to
    4 KB plus the stores' region).  ``record``: a list that
    receives one line per cycle of the AXI signals (for the C++ replay).

    Returns a dict: ``raw``/``der`` output payloads (ints), ``raw_cycles``/
    ``der_cycles`` (the cycle of each output), ``raw_in_stalls``/
    ``der_in_stalls`` (cycles a source waited after its first frame),
    ``status`` (underrun, write_stall, sync_error, axi_error, raw_frames,
    der_frames at the end) and ``mem`` (the model).
    """
    h, w = np.shape(raw_frames[0])
    n, npix = len(raw_frames), h * w
    dut = ExternalFrameStores(w, h, data_width=data_width, **params)
    mem = AxiMemoryModel(dut.axi, (base & ~0xFFF) + dut.memory_bytes, read_latency=latency,
                         max_outstanding=max_outstanding, stall=mem_stall, reorder=reorder,
                         seed=seed, fill=fill)
    res = {"raw_in_stalls": 0, "der_in_stalls": 0}
    shared = {"raw_got": 0, "der_sent": 0}
    timeout = timeout or 100 * n * npix + 20000
    tail = 4 * latency + 400         # the last write-back: up to 2 bursts, 2 beats per 3 clocks

    def may_send_der(j):
        if couple is None:
            return True
        return shared["raw_got"] >= min(j + couple + 1, (j // npix + 1) * npix)

    async def source(ctx, st, frames, bits, key, rng):
        ctx.set(Cat(dut.width, dut.height), w | (h << len(dut.width)))
        ctx.set(dut.base, base)
        payload = Cat(Value.cast(st.payload), st.valid)
        valid_bit = 1 << (bits + 2)
        j = 0
        for f, frame in enumerate(frames):
            for i, v in enumerate(np.asarray(frame).reshape(-1)):
                while (pix_stall and rng.random() < pix_stall) or \
                        (key == "der" and not may_send_der(j)):
                    ctx.set(st.valid, 0)
                    await ctx.tick()
                word = int(v) | (int(i == 0) << bits) | (int(i % w == w - 1) << (bits + 1))
                ctx.set(payload, word | valid_bit)
                while True:
                    _, _, ready = await ctx.tick().sample(st.ready)
                    if ready:
                        break
                    if f:
                        res[key + "_in_stalls"] += 1
                j += 1
                if key == "der":
                    shared["der_sent"] = j
            ctx.set(st.valid, 0)
            for _ in range(vblank):
                await ctx.tick()

    async def sink(ctx, st, key, rng):
        raw = Value.cast(st.payload)
        out, cycles = [], []
        held, last_ready, cycle = None, None, 0
        while len(out) < n * npix:
            ready = not (pix_stall and rng.random() < pix_stall)
            if key == "raw" and couple is not None:
                ready = ready and shared["raw_got"] - shared["der_sent"] <= couple + 8
            if ready != last_ready:
                ctx.set(st.ready, ready)
                last_ready = ready
            _, _, valid, p = await ctx.tick().sample(st.valid, raw)
            if held is not None:
                assert valid and p == held, f"{key}: payload changed or dropped while held"
            held = None
            if valid and ready:
                out.append(p)
                cycles.append(cycle)
                if key == "raw":
                    shared["raw_got"] = len(out)
            elif valid:
                held = p
            cycle += 1
            assert cycle < timeout, f"{key}: only {len(out)} of {n * npix} outputs in {cycle} cycles"
        ctx.set(st.ready, 0)
        res[key], res[key + "_cycles"] = out, cycles
        for _ in range(tail):           # let the last frame's write-back finish
            await ctx.tick()

    status = (dut.underrun, dut.write_stall, dut.sync_error, dut.axi_error,
              dut.raw_frames, dut.der_frames)

    async def monitor(ctx):
        while True:
            _, _, *values = await ctx.tick().sample(*status)
            res["status"] = dict(zip(("underrun", "write_stall", "sync_error", "axi_error",
                                      "raw_frames", "der_frames"), values))

    async def recorder(ctx):
        a = dut.axi
        sigs = (a.arvalid, a.araddr, a.arlen, a.arsize, a.arburst, a.arid,
                a.awvalid, a.awaddr, a.awlen, a.awsize, a.awburst, a.awid,
                a.wvalid, a.wdata, a.wstrb, a.wlast, a.rready, a.bready,
                a.arready, a.awready, a.wready, a.rvalid, a.rdata, a.rid, a.rresp, a.rlast,
                a.bvalid, a.bid, a.bresp)
        while True:
            _, _, *values = await ctx.tick().sample(*sigs)
            record.append(" ".join(f"{v:x}" for v in values))

    async def src_raw(ctx):
        await source(ctx, dut.raw_i, raw_frames, RAW_BITS, "raw", np.random.default_rng([seed, 1]))

    async def src_der(ctx):
        await source(ctx, dut.der_i, der_frames, DER_BITS, "der", np.random.default_rng([seed, 2]))

    async def sink_raw(ctx):
        await sink(ctx, dut.raw_o, "raw", np.random.default_rng([seed, 3]))

    async def sink_der(ctx):
        await sink(ctx, dut.der_o, "der", np.random.default_rng([seed, 4]))

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(mem.run, background=True)
    sim.add_testbench(monitor, background=True)
    if record is not None:
        sim.add_testbench(recorder, background=True)
    sim.add_testbench(src_raw, background=True)
    sim.add_testbench(src_der, background=True)
    sim.add_testbench(sink_raw)
    sim.add_testbench(sink_der)
    sim.run()
    res["mem"] = mem
    return res


def mismatches(out, frames, depth, bits):
    """Lanes that differ from the reference (lanes of frames < 0 are not compared),
    and flag errors (sof/eol)."""
    ref = ref_store(frames, depth, bits)
    h, w = np.shape(frames[0])
    npix = h * w
    lane_mask = (1 << bits) - 1
    bad = 0
    for n, r in enumerate(ref):
        r = r.reshape(-1)
        for i in range(npix):
            p = out[n * npix + i]
            sof = (p >> ((depth + 1) * bits)) & 1
            eol = (p >> ((depth + 1) * bits + 1)) & 1
            bad += (sof != (i == 0)) + (eol != (i % w == w - 1))
            for k in range(max(0, depth - n), depth + 1):
                bad += ((p >> (k * bits)) & lane_mask) != ((int(r[i]) >> (k * bits)) & lane_mask)
    return bad


def frame_ppc(cycles, npix):
    """Pixels per clock within each frame after the first (first to last pixel)."""
    return [npix / (cycles[(n + 1) * npix - 1] - cycles[n * npix] + 1)
            for n in range(1, len(cycles) // npix)]


def random_frames(seed, n, h, w):
    rng = np.random.default_rng(seed)
    return ([rng.integers(0, 256, (h, w)) for _ in range(n)],
            [rng.integers(0, 1 << 24, (h, w)) for _ in range(n)])


# --- parameters and layout -------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, message", [
    (dict(max_width=0, max_height=8), r"max_width must be an integer in \[1, 4096\], not 0"),
    (dict(max_width=8, max_height=5000), r"max_height must be an integer in \[1, 4096\], not 5000"),
    (dict(data_width=32), r"data_width must be 64, 128, 256 or 512, not 32"),
    (dict(data_width=96), r"data_width must be 64, 128, 256 or 512, not 96"),
    (dict(addr_width=8), r"addr_width must be an integer in \[12, 64\], not 8"),
    (dict(id_width=2), r"id_width must be an integer in \[1, 16\] giving at least 6 IDs"),
    (dict(burst_beats=12), r"burst_beats must be a power of two in \[1, 256\], not 12"),
    (dict(burst_beats=128, data_width=512),
     r"a burst of 128 beats of 512 bits is 8192 bytes, more than the 4 KB"),
    (dict(prefetch_bursts=0), r"prefetch_bursts must be an integer in \[1, 64\], not 0"),
    (dict(write_bursts=0), r"write_bursts must be an integer in \[1, 64\], not 0"),
    (dict(base_raw=100), r"base_raw must be a non-negative multiple of 4096, not 100"),
    (dict(base_der=4097), r"base_der must be a non-negative multiple of 4096, not 4097"),
    (dict(base_der=4096), r"the raw store \[0x0, 0x5000\) and the derivative store "
                          r"\[0x1000, 0x4000\) overlap"),
    (dict(addr_width=14), r"the raw store \[0x0, 0x5000\) does not fit in 14 address bits"),
    (dict(raw_depth=0), r"raw_depth must be a positive integer, not 0"),
    (dict(der_depth=-1), r"der_depth must be a non-negative integer, not -1"),
    (dict(hist_depth=-1), r"hist_depth must be a non-negative integer, not -1"),
    (dict(hist_depth=2, hist_shape=unsigned(9)), r"hist_shape must be 1 to 8 bits wide, not 9"),
    (dict(hist_depth=2, hist_shape=1, id_width=2), r"id_width must be an integer in \[1, 16\] giving at "
                                     r"least 8 IDs"),
])
def test_parameters_are_checked(kwargs, message):
    args = dict(max_width=32, max_height=8)
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        ExternalFrameStores(**args)


def test_memory_layout():
    dut = ExternalFrameStores(640, 480)
    assert dut.slot_raw == 307200 == slot_bytes(640, 480, 1)          # 75 pages
    assert dut.slot_der == 1228800                                     # 300 pages
    assert dut.regions == {"raw": (0, 5 * 307200), "der": (5 * 307200, 3 * 1228800)}
    assert dut.memory_bytes == 5222400
    odd = ExternalFrameStores(27, 5, base_raw=0x10000000, base_der=0x20000000)
    assert odd.slot_raw == odd.slot_der == 4096
    assert odd.regions == {"raw": (0x10000000, 5 * 4096), "der": (0x20000000, 3 * 4096)}
    single = ExternalFrameStores(32, 8, der_depth=0, id_width=2)
    assert not hasattr(single, "der_i") and len(single.underrun) == 4
    # The vote history: 2 frames of one byte per pixel after the derivative store.
    hist = ExternalFrameStores(640, 480, hist_depth=2, hist_shape=majority_layout())
    assert hist.slot_hist == 307200
    assert hist.regions["hist"] == (5222400, 3 * 307200)
    assert hist.memory_bytes == 5222400 + 3 * 307200
    assert len(hist.underrun) == 8 and len(hist.write_stall) == 3
    assert len(hist.hist_o.payload.data.as_value()) == 3 * 4
    with pytest.raises(TypeError, match="hist_shape must be a shape-like object, not None"):
        ExternalFrameStores(32, 8, hist_depth=2)


def test_signature_ports():
    dut = ExternalFrameStores(32, 8, data_width=128, addr_width=40, id_width=5)
    assert dut.axi.signature == AXI4Signature(addr_width=40, data_width=128, id_width=5)
    assert len(dut.axi.awaddr) == 40 and len(dut.axi.wdata) == 128 and len(dut.axi.wstrb) == 16
    assert len(dut.axi.arid) == 5 and len(dut.axi.rid) == 5
    assert len(dut.raw_o.payload.data.as_value()) == 5 * 8
    assert len(dut.der_o.payload.data.as_value()) == 3 * 24
    assert len(dut.underrun) == 6 and len(dut.write_stall) == 2


def test_converts_to_verilog():
    from amaranth.back import verilog
    text = verilog.convert(ExternalFrameStores(32, 8, data_width=64), name="axi_stores")
    for port in ("axi__arvalid", "axi__rdata", "axi__wstrb", "axi__wlast", "raw_o__payload",
                 "der_i__payload", "underrun"):
        assert port in text


def test_converts_without_the_derivative_store():
    from amaranth.back import verilog
    text = verilog.convert(ExternalFrameStores(32, 8, data_width=128, der_depth=0, id_width=2),
                           name="axi_raw_store")
    assert "raw_o__payload" in text and "der_o__payload" not in text


def test_connects_to_the_stage_tops():
    """The sensor: camera -> raw_i, raw_o -> DER, DER -> der_i, der_o -> OFC."""
    from amaranth.lib import wiring
    from ridgeflow.hdl.flow.stage_tops import build_stage
    m = Module()
    m.submodules.stores = stores = ExternalFrameStores(64, 16, data_width=128)
    m.submodules.der = der = build_stage("der", "paper", 64, 16, store="external")
    m.submodules.ofc = ofc = build_stage("ofc", "paper", 64, 16, store="external")
    wiring.connect(m, stores.raw_o, der.i)
    wiring.connect(m, der.o, stores.der_i)
    wiring.connect(m, stores.der_o, ofc.i)
    # the lockstep words are what the stage tops take: 5 raw frames (4 stored and the
    # current one), 3 derivative sets (2 stored and the new one)
    for a, b in ((stores.raw_o, der.i), (der.o, stores.der_i), (stores.der_o, ofc.i)):
        assert a.signature.members["payload"].shape == b.signature.members["payload"].shape
    assert Shape.cast(der.i.payload.shape()["data"].shape).width == 5 * 8
    assert Shape.cast(ofc.i.payload.shape()["data"].shape).width == 3 * 24
    from amaranth.back import rtlil
    assert "cell" in rtlil.convert(m, ports=[])       # the connected design elaborates
    # the wrong pairing is refused
    with pytest.raises(wiring.ConnectionError):
        wiring.connect(Module(), stores.raw_o, ofc.i)


# --- the memory model ------------------------------------------------------------------------

def run_master(steps, *, data_width=64, **kwargs):
    """Drive a bare AXI4 interface from ``steps`` (a coroutine on (ctx, axi)) against the model."""
    axi = AXI4Signature(addr_width=32, data_width=data_width, id_width=4).create()
    mem = AxiMemoryModel(axi, 1 << 16, **kwargs)
    out = {}

    async def bench(ctx):
        out["result"] = await steps(ctx, axi)

    m = Module()
    m.d.sync += Signal().eq(1)          # a design with a sync domain for the clock
    sim = Simulator(m)
    sim.add_clock(1e-8)
    sim.add_testbench(mem.run, background=True)
    sim.add_testbench(bench)
    sim.run()
    return mem, out.get("result")


async def handshake(ctx, axi, channel, **fields):
    for name, value in fields.items():
        ctx.set(getattr(axi, channel + name), value)
    ctx.set(getattr(axi, channel + "valid"), 1)
    cycles = 0
    while True:
        _, _, ready = await ctx.tick().sample(getattr(axi, channel + "ready"))
        cycles += 1
        if ready:
            break
    ctx.set(getattr(axi, channel + "valid"), 0)
    return cycles


@pytest.mark.parametrize("latency", [0, 5])
def test_memory_model_write_then_read(latency):
    async def steps(ctx, axi):
        ctx.set(axi.bready, 1)
        ctx.set(axi.rready, 1)
        ctx.set(Cat(axi.awsize, axi.awburst, axi.arsize, axi.arburst), 3 | (1 << 3) | (3 << 5) | (1 << 8))
        await handshake(ctx, axi, "aw", addr=0x1FF0, len=1, id=2)
        await handshake(ctx, axi, "w", data=0x1122334455667788, strb=0xFF, last=0)
        await handshake(ctx, axi, "w", data=0xAABBCCDDEEFF0011, strb=0x0F, last=1)
        wait = 0
        while True:
            _, _, bvalid, bid = await ctx.tick().sample(axi.bvalid, axi.bid)
            if bvalid:
                break
            wait += 1
        assert bid == 2 and wait == latency
        await handshake(ctx, axi, "ar", addr=0x1FF0, len=1, id=7)
        beats, wait = [], 0
        while len(beats) < 2:
            _, _, rvalid, rdata, rid, rlast = await ctx.tick().sample(
                axi.rvalid, axi.rdata, axi.rid, axi.rlast)
            if rvalid:
                beats.append((rdata, rid, rlast))
            elif not beats:
                wait += 1
        assert wait == latency
        return beats

    mem, beats = run_master(steps, read_latency=latency, fill=0x5A)
    assert beats == [(0x1122334455667788, 7, 0), (0x5A5A5A5AEEFF0011, 7, 1)]
    assert mem.read(0x1FF0, 16) == bytes.fromhex("8877665544332211" "1100ffee5a5a5a5a")
    assert mem.stats["ar"] == mem.stats["aw"] == 1


def test_memory_model_outstanding_limit():
    async def steps(ctx, axi):
        ctx.set(Cat(axi.arsize, axi.arburst), 3 | (1 << 3))
        accepted = 0
        ctx.set(axi.arvalid, 1)
        for _ in range(12):
            ctx.set(axi.araddr, 128 * accepted)
            _, _, ready = await ctx.tick().sample(axi.arready)
            accepted += ready
        return accepted

    mem, accepted = run_master(steps, read_latency=50, max_outstanding=8)
    assert accepted == 8 and mem.stats["max_reads"] == 8


async def _cross_4k(ctx, axi):
    ctx.set(Cat(axi.arsize, axi.arburst), 3 | (1 << 3))
    await handshake(ctx, axi, "ar", addr=0x0FC0, len=8)


async def _cross_4k_write(ctx, axi):
    ctx.set(Cat(axi.awsize, axi.awburst), 3 | (1 << 3))
    await handshake(ctx, axi, "aw", addr=0x1F80, len=31)


async def _wrap_burst(ctx, axi):
    ctx.set(Cat(axi.arsize, axi.arburst), 3 | (2 << 3))
    await handshake(ctx, axi, "ar", addr=0, len=3)


async def _early_wlast(ctx, axi):
    ctx.set(Cat(axi.awsize, axi.awburst), 3 | (1 << 3))
    await handshake(ctx, axi, "aw", addr=0, len=3)
    await handshake(ctx, axi, "w", data=1, strb=0xFF, last=1)


async def _missing_wlast(ctx, axi):
    ctx.set(Cat(axi.awsize, axi.awburst), 3 | (1 << 3))
    await handshake(ctx, axi, "aw", addr=0, len=0)
    await handshake(ctx, axi, "w", data=1, strb=0xFF, last=0)


async def _dropped_arvalid(ctx, axi):
    ctx.set(Cat(axi.arsize, axi.arburst), 3 | (1 << 3))
    ctx.set(axi.arvalid, 1)
    await ctx.tick()                   # not accepted (max_outstanding = 0)
    ctx.set(axi.arvalid, 0)
    await ctx.tick()
    await ctx.tick()


async def _changed_awaddr(ctx, axi):
    ctx.set(Cat(axi.awsize, axi.awburst), 3 | (1 << 3))
    ctx.set(axi.awvalid, 1)
    await ctx.tick()
    ctx.set(axi.awaddr, 64)
    await ctx.tick()
    await ctx.tick()


@pytest.mark.parametrize("steps, message", [
    (_cross_4k, r"crosses a 4 KB boundary \(4032 \+ 72 > 4096\)"),
    (_cross_4k_write, r"AW burst .* crosses a 4 KB boundary"),
    (_wrap_burst, r"ARBURST 2 is not INCR"),
    (_early_wlast, r"WLAST 1 on beat 0 of a 4-beat burst"),
    (_missing_wlast, r"WLAST 0 on beat 0 of a 1-beat burst"),
    (_dropped_arvalid, r"AR changed or dropped before ARREADY"),
    (_changed_awaddr, r"AW changed or dropped before AWREADY"),
])
def test_memory_model_protocol_checks(steps, message):
    with pytest.raises(AxiProtocolError, match=message):
        run_master(steps, read_latency=0, max_outstanding=0 if steps is _dropped_arvalid else 8,
                   max_outstanding_writes=0 if steps is _changed_awaddr else 8)


# --- the stores ------------------------------------------------------------------------------

@pytest.mark.parametrize("data_width, latency, pix_stall, mem_stall, reorder, shape", [
    (64, 0, 0.3, 0.3, False, (8, 32)),
    (64, 32, 0.2, 0.2, True, (8, 32)),
    (128, 0, 0.2, 0.4, True, (5, 27)),   # partial beats and bursts at every frame end
    (256, 0, 0.3, 0.3, True, (8, 32)),
    (256, 32, 0.0, 0.0, False, (8, 32)),
])
def test_stores_equal_numpy_model(data_width, latency, pix_stall, mem_stall, reorder, shape):
    n = 5
    raw, der = random_frames(data_width + latency, n, *shape)
    r = rtl_stores(raw, der, data_width=data_width, latency=latency, pix_stall=pix_stall,
                   mem_stall=mem_stall, reorder=reorder, seed=latency + 7)
    assert mismatches(r["raw"], raw, 4, RAW_BITS) == 0
    assert mismatches(r["der"], der, 2, DER_BITS) == 0
    st = r["status"]
    assert st["axi_error"] == 0 and st["sync_error"] == 0
    assert st["raw_frames"] == n and st["der_frames"] == n
    # No vertical blanking: the t-1 channels (the hazard rule) must wait at each frame start.
    assert st["underrun"] & 0b010001
    assert r["mem"].stats["max_reads"] <= 8


def test_first_frames_read_the_memory_contents():
    """Slots never written read what the memory holds (here a constant fill)."""
    raw, der = random_frames(3, 3, 4, 16)
    r = rtl_stores(raw, der, data_width=64, latency=2, fill=0xA5)
    for n in range(3):
        for p in r["raw"][n * 64:(n + 1) * 64]:
            for k in range(4 - n):
                assert (p >> (8 * k)) & 0xFF == 0xA5
        for p in r["der"][n * 64:(n + 1) * 64]:
            for k in range(max(0, 2 - n)):
                assert (p >> (24 * k)) & 0xFFFFFF == 0xA5A5A5
    assert mismatches(r["raw"], raw, 4, RAW_BITS) == 0
    assert mismatches(r["der"], der, 2, DER_BITS) == 0


def test_full_rate_when_the_memory_keeps_up():
    """256-bit bus, 32 clocks of latency, the sensor's coupling (DER between the stores)
    and 6 lines of vertical blanking: one pixel per clock, no stall, no underrun."""
    h, w, n = 8, 64, 4
    raw, der = random_frames(11, n, h, w)
    r = rtl_stores(raw, der, data_width=256, latency=32, couple=2 * w + 19, vblank=6 * w)
    assert mismatches(r["raw"], raw, 4, RAW_BITS) == 0
    assert mismatches(r["der"], der, 2, DER_BITS) == 0
    assert min(frame_ppc(r["raw_cycles"], h * w)) >= 0.95
    assert min(frame_ppc(r["der_cycles"], h * w)) >= 0.95
    assert r["raw_in_stalls"] == 0 and r["der_in_stalls"] == 0
    st = r["status"]
    assert st["underrun"] == 0 and st["write_stall"] == 0 and st["axi_error"] == 0


# --- the C++ twin ----------------------------------------------------------------------------

@pytest.mark.skipif(shutil.which("g++") is None, reason="g++ is not installed")
def test_cpp_axi_memory(tmp_path):
    """The C++ header: self-checks, and the same outputs as the Python model cycle for cycle
    on a recorded run of the stores (random stalls and reordering)."""
    from ridgeflow.sim.harness.verilator_backend import HARNESS_DIR as header_dir
    exe = tmp_path / "test_axi_memory"
    subprocess.run(["g++", "-std=c++17", "-O1", "-Wall", "-Wextra", "-Werror",
                    f"-I{header_dir}", str(CPP_DIR / "test_axi_memory.cpp"), "-o", str(exe)],
                   check=True)

    record = []
    raw, der = random_frames(5, 3, 4, 16)
    seed, latency, stall = 9, 3, 0.3
    r = rtl_stores(raw, der, data_width=64, latency=latency, mem_stall=stall, reorder=True,
                   seed=seed, fill=0x3C, record=record)
    assert mismatches(r["raw"], raw, 4, RAW_BITS) == 0
    mem = r["mem"]
    trace = tmp_path / "trace.txt"
    header = (f"{mem.data_bytes} {mem.size} {latency} {latency} 8 8 {stall!r} 1 {seed} "
              f"{0x3C}")
    trace.write_text(header + "\n" + "\n".join(record) + "\n")
    run = subprocess.run([str(exe), str(trace)], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "0 mismatches" in run.stdout and f"{mem.stats['ar']} AR" in run.stdout


# --- full frames in Verilator with the C++ memory ---------------------------------------------

def build_verilator_bench(data_width, directory, max_width=640, max_height=480):
    """Build the bench (``cpp/axi_stores_bench.cpp``) for ``data_width``; returns
    ``run(w, h, frames, vblank_lines, latency, couple, stall) -> dict``."""
    from amaranth.back import verilog
    directory = Path(directory)
    from ridgeflow.sim.harness.verilator_backend import HARNESS_DIR as header_dir
    dut = ExternalFrameStores(max_width, max_height, data_width=data_width)
    (directory / "axi_stores.v").write_text(verilog.convert(dut, name="axi_stores"))
    subprocess.run(["verilator", "--cc", "--exe", "--build", "-j", "2", "-Wno-fatal",
                    "-Wno-WIDTH", "--top-module", "axi_stores", "-Mdir", str(directory / "obj"),
                    "-CFLAGS", f"-O1 -std=c++17 -I{header_dir}", "-o", "bench",
                    str(directory / "axi_stores.v"), str(CPP_DIR / "axi_stores_bench.cpp")],
                   check=True, capture_output=True)
    exe = directory / "obj" / "bench"

    def run(w, h, frames, vblank_lines, latency, couple=1, stall=0.0):
        out = subprocess.run([str(exe), str(w), str(h), str(frames), str(vblank_lines),
                              str(latency), str(data_width // 8), str(couple), repr(stall),
                              str(dut.memory_bytes)], check=True, capture_output=True, text=True)
        f = out.stdout.split()
        return {f[k]: float(f[k + 1]) for k in range(0, len(f) - 1, 2)}
    return run


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("verilator") is None, reason="verilator is not installed")
def test_verilator_full_frames(tmp_path):
    """640x480 at 128 bits through the exported Verilog and the C++ memory: exact data,
    one pixel per clock at 32 clocks of latency with 10 lines of blanking; exact data at
    100 clocks of latency with 30 % memory stalls."""
    run = build_verilator_bench(128, tmp_path)
    r = run(640, 480, 3, 10, 32)
    assert r["bad"] == 0 and r["ppc"] >= 0.99, r
    assert r["underrun"] == 0 and r["write_stall"] == 0 and r["axi_error"] == 0, r
    r = run(640, 96, 4, 10, 100, stall=0.3)
    assert r["bad"] == 0 and r["axi_error"] == 0 and 0.9 <= r["ppc"] <= 0.95, r


# --- the throughput table of the module docstring ---------------------------------------------

def measure(data_width, latency, h=16, w=64, n=4):
    """(pixels per clock within frames, coupled; turnaround clocks raw, der, uncoupled)."""
    raw, der = random_frames(1, n, h, w)
    c = rtl_stores(raw, der, data_width=data_width, latency=latency, couple=2 * w + 19,
                   vblank=12 * w)
    ppc = min(frame_ppc(c["raw_cycles"], h * w) + frame_ppc(c["der_cycles"], h * w))
    u = rtl_stores(raw, der, data_width=data_width, latency=latency)
    turn = [max(u[k + "_cycles"][f * h * w] - u[k + "_cycles"][f * h * w - 1]
                for f in range(1, n)) for k in ("raw", "der")]
    return ppc, turn


def test_last_beat_writes_only_the_frames_bytes():
    """A frame that ends inside a beat: its last beat's strobes cover only its pixels,
    so the bytes after them in the slot keep what the memory held (the fill)."""
    raw, der = random_frames(2, 3, 3, 5)                    # 3 frames of 5x3: a partial beat
    r = rtl_stores(raw, der, data_width=128, latency=2, fill=0xA5)
    from ridgeflow.hdl.memory.axi_frame_store import slot_bytes
    slot_raw, slot_der = slot_bytes(5, 3, 1), slot_bytes(5, 3, 4)
    base_der = 5 * slot_raw                                # after the 4 + 1 raw slots
    mem = r["mem"]
    for n in range(2):                                     # frame n is in slot n
        raw_slot = mem.read(n * slot_raw, 16)
        assert list(raw_slot[:15]) == [int(v) for v in np.ravel(raw[n])]
        assert raw_slot[15] == 0xA5
        der_slot = mem.read(base_der + n * slot_der, 64)
        assert der_slot[60:] == bytes([0xA5]) * 4          # pixel 15 of the last beat
        assert der_slot[:60] != bytes([0xA5]) * 60


def test_a_run_time_base_address_moves_every_store():
    """``base`` offsets every burst (its bits 11:0 ignored): the output is the same, the
    frames sit at ``base`` + their slot, and nothing below ``base`` is touched."""
    from ridgeflow.hdl.memory.axi_frame_store import slot_bytes
    raw, der = random_frames(4, 3, 3, 5)
    base = 3 * 4096
    r = rtl_stores(raw, der, data_width=128, latency=2, fill=0xA5, base=base + 0x7FF)
    assert mismatches(r["raw"], raw, 4, RAW_BITS) == 0
    assert mismatches(r["der"], der, 2, DER_BITS) == 0
    assert r["status"]["axi_error"] == 0 and r["status"]["sync_error"] == 0
    mem = r["mem"]
    assert mem.stats["min_addr"] == base               # no burst below it, read or write
    assert mem.read(0, base) == bytes([0xA5]) * base
    slot_raw = slot_bytes(5, 3, 1)
    for n in range(3):
        assert list(mem.read(base + n * slot_raw, 15)) == [int(v) for v in np.ravel(raw[n])]


if __name__ == "__main__":
    args = sys.argv[1:]
    if args and args[0] == "--verilator":       # 640x480, 10 lines of blanking
        import tempfile
        for dw in [int(a) for a in args[1:]] or [64, 128, 256]:
            with tempfile.TemporaryDirectory() as tmp:
                run = build_verilator_bench(dw, tmp)
                for lat in (0, 32, 100):
                    r = run(640, 480, 4, 10, lat)
                    print(f"data_width {dw:3d} latency {lat:3d}: {r['ppc']:.3f} pixels/clock, "
                          f"{int(r['bad'])} bad lanes, underrun {int(r['underrun'])}", flush=True)
        sys.exit(0)
    for dw in [int(a) for a in args] or [64, 128, 256]:
        for lat in (0, 32, 100):
            ppc, turn = measure(dw, lat)
            print(f"data_width {dw:3d} latency {lat:3d}: {ppc:.3f} pixels/clock, "
                  f"turnaround raw {turn[0]} der {turn[1]} clocks", flush=True)
