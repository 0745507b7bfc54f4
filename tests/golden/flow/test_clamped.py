"""The range guard of the integer model: which pixels' raw flow the clamp limits."""

import cv2
import numpy as np
import pytest

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.golden.flow.ridge import clamp_hit, divide_clamp, ridge_flow_fixed

PAPER = CONFIGS["paper"]


def fast_texture(n, h, w, du, dv, seed=1, blur=6.0):
    """A smooth random texture translating by (du, dv) px/frame (oldest first)."""
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (h + 200, w + 200)), (0, 0), blur)
    base = (base - base.min()) / np.ptp(base) * 230 + 10
    return [np.clip(cv2.warpAffine(base, np.float32([[1, 0, du * k - 100],
                                                      [0, 1, dv * k - 100]]), (w, h)),
                    0, 255).astype(np.uint8) for k in range(n)]


def test_clamp_hit_is_the_limited_division():
    """clamp_hit is true exactly where the exact rounded quotient leaves the clamp range,
    and divide_clamp keeps its result (the range, rounding half up, 0 where d <= 0)."""
    rng = np.random.default_rng(3)
    f = PAPER.flow_frac_bits
    d = rng.integers(1, 5000, 20000)
    n = rng.integers(-20 * 5000, 20 * 5000, 20000)
    # around both bounds exactly: n / d = bound +- one rounding step
    d[:400] = 1 << 10
    n[:200] = rng.integers(6 << 10, 8 << 10, 200)
    n[200:400] = -rng.integers(7 << 10, 9 << 10, 200)
    d[-50:] = rng.integers(-3, 1, 50)                  # no division
    exact = np.where(d > 0, np.floor((np.abs(n) * (1 << (f + 1))) / np.maximum(d, 1)), 0)
    r = (exact.astype(np.int64) + 1) >> 1               # round half up, unclamped
    hi, lo = PAPER.flow_max << f, (-PAPER.flow_min) << f
    want = (d > 0) & np.where(n < 0, r > lo, r > hi)
    assert (clamp_hit(n, d, PAPER) == want).all()
    assert want.sum() > 1000 and (~want).sum() > 1000
    q = divide_clamp(n, d, PAPER)
    ref = np.where(d > 0, np.where(n < 0, -np.minimum(r, lo), np.minimum(r, hi)), 0)
    assert (q == ref).all()
    # a result exactly at the bound is not clamped; one step beyond it is
    edge = np.array([7 << 10, (7 << 10) + 8, -(8 << 10), -(8 << 10) - 8])
    assert clamp_hit(edge, np.full(4, 1 << 10), PAPER).tolist() == [False, True, False, True]


def random_tensor(rng, h, w, cfg):
    """Tensors of random gradients: well and ill conditioned, flat, fast and slow."""
    g = rng.integers(-300, 300, (h, w, 3))
    g[rng.random((h, w)) < 0.15] = 0
    g[rng.random((h, w)) < 0.3] //= 40
    t = np.stack([g[..., a] * g[..., b] for a, b in
                  ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))], -1) // 4
    lo, hi = -(1 << (cfg.tensor_bits_y - 1)), (1 << (cfg.tensor_bits_y - 1)) - 1
    return np.clip(t, lo, hi)


def test_ridge_clamped_flags():
    """Flagged pixels divided (det > 0) and have u or v at a bound."""
    rng = np.random.default_rng(4)
    T = random_tensor(rng, 12, 40, PAPER)
    r = ridge_flow_fixed(T, PAPER)
    f = PAPER.flow_frac_bits
    at_bound = ((r.raw == PAPER.flow_max << f) | (r.raw == PAPER.flow_min << f)).any(-1)
    assert r.clamped.any() and (r.valid & ~r.clamped).any()
    assert not (r.clamped & ~r.valid).any()
    assert (at_bound[r.clamped]).all()
    assert r.clamped.dtype == bool and r.clamped.shape == T.shape[:2]


@pytest.mark.parametrize("cfg", ["paper", "improved"])
def test_the_count_of_a_fast_and_a_slow_texture(cfg):
    c = CONFIGS[cfg]
    model = FlowModel(c)
    slow = model.flow(fast_texture(c.frames_needed, 16, 40, 1.5, -0.5))
    fast = model.flow(fast_texture(c.frames_needed, 16, 40, 11.0, 0.0))
    assert slow.clamped_share < 0.01          # a stray ill-conditioned pixel at most
    assert fast.clamped_count > 0.05 * 16 * 40
    assert fast.clamped_share == fast.clamped_count / (16 * 40)
    assert (fast.clamped == fast.ridge["clamped"]).all()
    # the float reference flags the same kind of pixels
    flt = FlowModel(c, "float").flow(fast_texture(c.frames_needed, 16, 40, 11.0, 0.0))
    assert flt.clamped_count > 0.05 * 16 * 40
