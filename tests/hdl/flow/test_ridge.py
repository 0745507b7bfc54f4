"""RidgeFlow against ridgeflow.golden.flow.ridge.ridge_flow_fixed, bit for bit, with stalls."""

from dataclasses import replace

import numpy as np
import pytest
from amaranth.back import rtlil
from amaranth.hdl import Module, Signal, signed
from amaranth.sim import Simulator

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.flow.ridge import ridge_flow_fixed
from ridgeflow.hdl.flow.ridge import RidgeFlow, min_width, ridge_k
from ridgeflow.sim.harness.pysim_stream import frames_to_payloads, payloads_to_frames, run_stream


def random_tensor(rng, h, w, cfg):
    """Tensors that hit the det gate both ways, zero determinants, the clamps."""
    g = rng.integers(-300, 300, (h, w, 3))
    g[rng.random((h, w)) < 0.15] = 0                       # flat: det 0
    small = rng.random((h, w)) < 0.3
    g[small] //= 40                                        # near-singular: gated
    t = np.stack([g[..., a] * g[..., b] for a, b in
                  ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))], -1) // 4
    sat = rng.random((h, w)) < 0.05
    t[sat] = rng.choice([-32768, 32764], (int(sat.sum()), 6))   # saturating values
    t[..., :3] = np.abs(t[..., :3])
    lo, hi = -(1 << (cfg.tensor_bits_y - 1)), (1 << (cfg.tensor_bits_y - 1)) - 1
    return np.clip(t, lo, hi)


def ref_ridge(frames, cfg):
    out = []
    for T in frames:
        r = ridge_flow_fixed(T, cfg)
        out.append([[{"u": int(r.raw[y, x, 0]), "v": int(r.raw[y, x, 1]),
                      "valid": int(r.valid[y, x])} for x in range(T.shape[1])]
                    for y in range(T.shape[0])])
    return out


def rtl_ridge(frames, cfg, stall, seed=0, errors=None, max_width=None):
    """The RTL's output frames; ``errors`` (a list) collects every clock's ``error``."""
    w = max_width or max(f.shape[1] for f in frames)
    h = max(f.shape[0] for f in frames)
    dut = RidgeFlow(cfg, max_width=w, max_height=h)
    payloads, side = frames_to_payloads([f.tolist() for f in frames],
                                        width=dut.width, height=dut.height)

    def watch(sim, dut):
        async def error_monitor(ctx):
            async for *_, e in ctx.tick().sample(dut.error):
                errors.append(e)
        sim.add_testbench(error_monitor, background=True)

    out = run_stream(dut, payloads, len(payloads), stall, stall, seed, sideband=side,
                     extra_setup=watch if errors is not None else None)
    return payloads_to_frames(out), dut


@pytest.mark.parametrize("cfg_name,stall", [("paper", 0.0), ("paper", 0.3),
                                            ("algorithm1", 0.3)])
def test_ridge_matches_golden(cfg_name, stall):
    cfg = CONFIGS[cfg_name]
    rng = np.random.default_rng(4)
    # one pixel wider than the row feedback's narrowest frame, and the narrowest
    w = min_width(cfg)
    frames = [random_tensor(rng, 5, w + 1, cfg), random_tensor(rng, 4, w, cfg)]
    errors = []
    got, _ = rtl_ridge(frames, cfg, stall, seed=3, errors=errors)
    assert got == ref_ridge(frames, cfg)
    assert errors and not any(errors)


def test_ridge_error_on_a_narrow_frame():
    """A frame one pixel narrower than min_width raises the sticky error flag."""
    cfg = CONFIGS["paper"]
    rng = np.random.default_rng(5)
    errors = []
    rtl_ridge([random_tensor(rng, 3, min_width(cfg) - 1, cfg)], cfg, 0.0, errors=errors,
              max_width=32)
    assert errors[0] == 0 and errors[-1] == 1


def test_ridge_exercises_gate_k_saturation_and_clamps():
    cfg = CONFIGS["paper"]
    rng = np.random.default_rng(4)
    T = random_tensor(rng, 5, 26, cfg)
    r = ridge_flow_fixed(T, cfg)
    assert r.gate.any() and (~r.gate).any() and (~r.valid).any()
    f = cfg.flow_frac_bits
    assert (r.raw == -8 << f).any() and (r.raw == 7 << f).any()


def test_min_width_is_checked():
    cfg = CONFIGS["paper"]
    dut = RidgeFlow(cfg, 64, 8)
    assert dut.min_width == 27
    with pytest.raises(ValueError, match="max_width must be at least 27"):
        RidgeFlow(cfg, 16, 8)


@pytest.mark.parametrize("k_max", [None, 1000, 0])
def test_ridge_k_exact_at_the_clamp(k_max):
    """K from shifts and adds and the clamp from a compare on RSS, against the formula
    of ridgeflow.golden.flow.ridge; around the clamp's threshold, both ends of the range, at random."""
    cfg = CONFIGS["paper"] if k_max is None else replace(CONFIGS["paper"], k_max=k_max)
    mul, shift = cfg.k_scale
    bits = cfg.intervals["rss"].bits
    m = Module()
    rss = Signal(signed(bits))
    k = Signal(ridge_k(rss, cfg).shape())
    m.d.comb += k.eq(ridge_k(rss, cfg))
    edge = -(-((cfg.k_max + 1) << shift) // mul)
    lo, hi = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
    rng = np.random.default_rng(7)
    values = [lo, lo + 1, -1, 0, 1, 2, hi - 1, hi, *range(edge - 40, edge + 40),
              *(int(x) for x in rng.integers(lo, hi, 300, endpoint=True)),
              *(int(x) for x in rng.integers(0, 3 * edge, 300))]

    async def bench(ctx):
        for x in values:
            ctx.set(rss, x)
            assert ctx.get(k) == min((max(x, 0) * mul) >> shift, cfg.k_max), x

    sim = Simulator(m)
    sim.add_testbench(bench)
    sim.run()


def test_ridge_multipliers_are_the_variable_ones():
    """15 variable multiplies (T and thetaN products, A1*A2, T5*A2, T6*A1); K has none."""
    text = rtlil.convert(RidgeFlow(CONFIGS["paper"], 32, 8))
    assert text.count("cell $mul ") == 15
