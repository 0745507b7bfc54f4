# amaranth: UnusedElaboratable=no
import numpy as np
import pytest
from amaranth.hdl import signed, unsigned
from amaranth.lib import data

from ridgeflow.hdl.stream.pixel import pixel_layout
from ridgeflow.hdl.stream.skid_buffer import SkidBuffer
from ridgeflow.sim.harness.pysim_stream import ready_is_registered, record_transfers, run_stream

STALLS = [(0.0, 0.0), (0.3, 0.3), (0.7, 0.1), (0.1, 0.7)]


def ref_skid(payloads):
    return list(payloads)


def rtl_skid(layout, payloads, stall, seed):
    return run_stream(SkidBuffer(layout), payloads, len(payloads), *stall, seed=seed)


@pytest.mark.parametrize("stall", STALLS)
@pytest.mark.parametrize("seed", [0, 1])
def test_int_payload(stall, seed):
    rng = np.random.default_rng(seed)
    payloads = [int(v) for v in rng.integers(-128, 128, 200)]
    assert rtl_skid(signed(8), payloads, stall, seed) == ref_skid(payloads)


@pytest.mark.parametrize("stall", STALLS)
def test_pixel_payload(stall):
    layout = pixel_layout(data.StructLayout({"a": signed(4), "b": unsigned(3)}))
    rng = np.random.default_rng(5)
    payloads = [{"data": {"a": int(a), "b": int(b)}, "sof": int(s), "eol": int(e)}
                for a, b, s, e in zip(rng.integers(-8, 8, 100), rng.integers(0, 8, 100),
                                      rng.integers(0, 2, 100), rng.integers(0, 2, 100))]
    assert rtl_skid(layout, payloads, stall, 3) == ref_skid(payloads)


def test_latency_and_throughput():
    dut = SkidBuffer(unsigned(8))
    cycles = {}
    out = run_stream(dut, list(range(50)), 50, extra_setup=record_transfers(cycles))
    assert out == list(range(50))
    assert cycles["o"] == [c + 1 for c in cycles["i"]]                   # latency 1
    assert cycles["i"] == list(range(cycles["i"][0], cycles["i"][0] + 50))  # 1 per clock


def test_ready_registered():
    assert ready_is_registered(SkidBuffer(unsigned(8)), 1)


def test_bad_layout():
    with pytest.raises(TypeError,
                       match=r"^Skid buffer layout must be a shape-like object, not 'x'$"):
        SkidBuffer("x")
