# amaranth: UnusedElaboratable=no
"""PixelMap: one function or a list of pipeline stages, the same outputs under stalls."""

import numpy as np
import pytest
from amaranth.hdl import signed, unsigned
from amaranth.lib import data

from ridgeflow.hdl.stream.pixel_map import PixelMap
from ridgeflow.sim.harness.pysim_stream import record_transfers, run_stream

STALLS = [(0.0, 0.0), (0.3, 0.3), (0.7, 0.1), (0.1, 0.7)]
IN = data.StructLayout({"a": signed(8), "b": unsigned(8)})
OUT = data.StructLayout({"s": signed(12), "d": signed(10)})


def _payloads(n, seed):
    rng = np.random.default_rng(seed)
    return [{"data": {"a": int(a), "b": int(b)}, "sof": int(s), "eol": int(e)}
            for a, b, s, e in zip(rng.integers(-128, 128, n), rng.integers(0, 256, n),
                                  rng.integers(0, 2, n), rng.integers(0, 2, n))]


def _expected(payloads):
    return [{"data": {"s": p["data"]["a"] * 3 + p["data"]["b"],
                      "d": p["data"]["a"] - (p["data"]["b"] >> 1)},
             "sof": p["sof"], "eol": p["eol"]} for p in payloads]


def _one(d):
    return {"s": d.a * 3 + d.b, "d": d.a - (d.b >> 1)}


STAGED = [lambda d: {"a3": d.a * 3, "b": d.b, "a": d.a},       # a dict ...
          lambda r: [r["a3"] + r["b"], r["a"] - (r["b"] >> 1)],  # ... a list ...
          lambda r: {"s": r[0], "d": r[1]}]                       # ... the output


@pytest.mark.parametrize("stall", STALLS)
@pytest.mark.parametrize("function", [_one, STAGED], ids=["one", "staged"])
def test_same_outputs(function, stall):
    payloads = _payloads(120, 4)
    dut = PixelMap(IN, OUT, function)
    assert run_stream(dut, payloads, len(payloads), *stall, seed=7) == _expected(payloads)


@pytest.mark.parametrize("function, latency", [(_one, 2), (STAGED, 4)])
def test_latency_and_throughput(function, latency):
    dut = PixelMap(IN, OUT, function)
    assert dut.latency == latency
    cycles = {}
    payloads = _payloads(40, 1)
    out = run_stream(dut, payloads, 40, extra_setup=record_transfers(cycles))
    assert out == _expected(payloads)
    assert cycles["o"] == [c + latency for c in cycles["i"]]
    assert cycles["i"] == list(range(cycles["i"][0], cycles["i"][0] + 40))


@pytest.mark.parametrize("stall", STALLS[:2])
def test_position_with_stages(stall):
    dut = PixelMap(unsigned(8), unsigned(8), [lambda d, pos: pos.x * 16 + pos.y + d,
                                              lambda v: v + 1],
                   position=True, max_width=8, max_height=4)
    assert dut.latency == 3

    def setup(sim, dut):
        async def size(ctx):
            ctx.set(dut.width, 4)
            ctx.set(dut.height, 2)
        sim.add_testbench(size)

    payloads = [{"data": k, "sof": int(k % 8 == 0), "eol": int(k % 4 == 3)} for k in range(16)]
    out = run_stream(dut, payloads, 16, *stall, seed=2, extra_setup=setup)
    assert out == [{"data": (k % 4) * 16 + (k % 8) // 4 + k + 1, "sof": p["sof"],
                    "eol": p["eol"]} for k, p in enumerate(payloads)]


def test_bad_function():
    with pytest.raises(TypeError, match="function must be callable or a non-empty list"):
        PixelMap(IN, OUT, [])
    with pytest.raises(TypeError, match="function must be callable or a non-empty list"):
        PixelMap(IN, OUT, [_one, 3])
