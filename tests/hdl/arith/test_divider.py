"""FlowDivider against ridgeflow.golden.flow.ridge.divide_clamp, with the clock enable toggling."""

from types import SimpleNamespace

import numpy as np
import pytest

from amaranth.sim import Simulator

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.flow.ridge import divide_clamp
from ridgeflow.hdl.arith.divider import FlowDivider

CFG = CONFIGS["paper"]


def ref_divide(ns, ds, cfg=CFG):
    return divide_clamp(np.array(ns, np.int64), np.array(ds, np.int64), cfg).tolist()


def rtl_divide(ns, ds, ce_pattern, cfg=CFG, n_bits=36, d_bits=36):
    dut = FlowDivider(n_bits, d_bits, cfg.flow_frac_bits, cfg.quotient_bits, cfg.flow_min,
                      cfg.flow_max)
    out = []

    async def tb(ctx):
        pending = list(zip(ns, ds))
        inflight = []                  # values entered, in order
        step = 0
        while len(out) < len(ns):
            ce = ce_pattern(step)
            step += 1
            if ce and pending:
                n, d = pending.pop(0)
                ctx.set(dut.n, n)
                ctx.set(dut.d, d)
                inflight.append(True)
            elif ce:
                ctx.set(dut.n, 0)
                ctx.set(dut.d, 0)
                inflight.append(False)
            ctx.set(dut.ce, ce)
            await ctx.tick()
            if ce and len(inflight) >= dut.latency:
                if inflight[len(inflight) - dut.latency]:
                    out.append(ctx.get(dut.q))

    sim = Simulator(dut)
    sim.add_clock(1e-6)
    sim.add_testbench(tb)
    sim.run()
    return out


CASES = [
    (1, 128), (-1, 128), (3, 128), (100, 10), (-100, 10), (10**9, 1), (-10**9, 1),
    (7 * 64, 64), (-8 * 64 - 1, 64), (0, 5), (5, 0), (5, -3), (2**33 - 1, 2**34 - 1),
    (-(2**33), 3), (2**33 - 1, 2**33 - 1), (12345, 67890),
]


@pytest.mark.parametrize("stall", [0.0, 0.4])
def test_divider_matches_golden(stall):
    rng = np.random.default_rng(11)
    ns = [c[0] for c in CASES] + rng.integers(-2**33, 2**33, 60).tolist() \
        + rng.integers(-2**12, 2**12, 30).tolist()
    ds = [c[1] for c in CASES] + rng.integers(-2**20, 2**34, 60).tolist() \
        + rng.integers(1, 2**10, 30).tolist()
    pattern = rng.random(10000) >= stall
    assert rtl_divide(ns, ds, lambda s: int(pattern[s])) == ref_divide(ns, ds)


def test_divider_matches_golden_on_every_small_operand():
    """All 8-bit numerators against all 6-bit denominators (F = 2, Q = 6, clamp [-4, 3]):
    every partial-remainder sign pattern of the non-restoring steps, overflow included."""
    small = SimpleNamespace(flow_frac_bits=2, quotient_bits=6, flow_min=-4, flow_max=3)
    ns, ds = np.meshgrid(np.arange(-128, 128), np.arange(-32, 32))
    ns, ds = ns.ravel().tolist(), ds.ravel().tolist()
    got = rtl_divide(ns, ds, lambda s: 1, small, n_bits=8, d_bits=6)
    assert got == ref_divide(ns, ds, small)


def test_divider_parameter_errors():
    with pytest.raises(ValueError, match="cannot reach the clamp"):
        FlowDivider(36, 36, 6, 9, -8, 7)
    with pytest.raises(ValueError, match="clamp range must contain 0"):
        FlowDivider(36, 36, 6, 11, 1, 7)
