"""The integer model's per-pixel confidence: a log2 code of the regularised tensor's
smallest eigenvalue, at the output's pixels, 0 where the output is not valid."""

import cv2
import numpy as np
import pytest

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.golden.flow.ridge import (CONFIDENCE_BITS, CONFIDENCE_OFFSET, bit_length,
                                         confidence_code, ridge_flow_fixed)

PAPER = CONFIGS["paper"]


def texture(n, h, w, du, dv, seed=1, blur=3.0):
    """A smooth random texture translating by (du, dv) px/frame (oldest first)."""
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (h + 100, w + 100)), (0, 0), blur)
    base = (base - base.min()) / np.ptp(base) * 230 + 10
    return [np.clip(cv2.warpAffine(base, np.float32([[1, 0, du * k - 50],
                                                      [0, 1, dv * k - 50]]), (w, h)),
                    0, 255).astype(np.uint8) for k in range(n)]


def test_bit_length_is_the_leading_one():
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.integers(-10, 1 << 36, 5000), 1 << np.arange(36),
                        (1 << np.arange(1, 37)) - 1, [0, -1]])
    want = [int(v).bit_length() if v > 0 else 0 for v in x]
    assert bit_length(x).tolist() == want


def test_confidence_code_saturates_and_is_0_without_a_division():
    rng = np.random.default_rng(2)
    det = rng.integers(-1000, 1 << 35, 20000)
    det[:100] = 0
    det[100:2000] = rng.integers(1, 1 << 12, 1900)
    tr = rng.integers(1, 1 << 19, 20000)
    c = confidence_code(det, tr)
    raw = np.array([int(d).bit_length() - int(t).bit_length() + CONFIDENCE_OFFSET
                    for d, t in zip(det, tr)])
    want = np.where(det > 0, np.clip(raw, 1, (1 << CONFIDENCE_BITS) - 1), 0)
    assert (c == want).all()
    assert (c[det <= 0] == 0).all() and ((c >= 1) & (c <= 15))[det > 0].all()
    assert (raw > 15).any() and ((raw < 1) & (det > 0)).any()   # both bounds reached


def random_tensor(rng, h, w, cfg):
    """Sums of two random rank-one tensors: well and ill conditioned, flat, weak."""
    t = 0
    for _ in range(2):
        g = rng.integers(-300, 300, (h, w, 3))
        g[rng.random((h, w)) < 0.15] = 0
        g[rng.random((h, w)) < 0.3] //= 40
        t = t + np.stack([g[..., a] * g[..., b] for a, b in
                          ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))], -1) // 8
    lo, hi = -(1 << (cfg.tensor_bits_y - 1)), (1 << (cfg.tensor_bits_y - 1)) - 1
    return np.clip(t, lo, hi)


@pytest.mark.parametrize("cfg", ["paper", "algorithm1", "improved"])
def test_ridge_confidence_is_the_code_of_det_and_the_regularised_trace(cfg):
    c = CONFIGS[cfg]
    T = random_tensor(np.random.default_rng(5), 12, 40, c)
    r = ridge_flow_fixed(T, c)
    tr = T[..., 0] + T[..., 1] + 2 * r.k
    assert (r.confidence == confidence_code(r.det, tr)).all()
    assert (r.confidence[~r.valid] == 0).all() and (r.confidence[r.valid] >= 1).all()
    assert len(np.unique(r.confidence[r.valid])) >= 5


@pytest.mark.parametrize("cfg", ["paper", "improved"])
def test_flow_stages_confidence_at_the_output(cfg):
    c = CONFIGS[cfg]
    st = FlowModel(c).flow(texture(c.frames_needed, 40, 48, 0.7, -0.4))
    conf = st.confidence
    assert conf.shape == st.valid.shape
    assert (conf[~st.valid] == 0).all() and (conf[st.valid] >= 1).all()
    assert (conf[st.valid] == st.ridge["confidence"][st.valid]).all()
    assert (~st.valid).any() and st.valid.any()
    # a flat frame gives nothing to trust; a low-contrast copy of the texture less
    flat = FlowModel(c).flow([np.full((40, 48), 90, np.uint8)] * c.frames_needed)
    assert (flat.confidence == 0).all()
    low = FlowModel(c).flow([(f // 8 + 100).astype(np.uint8)
                             for f in texture(c.frames_needed, 40, 48, 0.7, -0.4)])
    both = st.valid & low.valid
    assert np.mean(low.confidence[both]) < np.mean(conf[both]) - 2


def test_float_model_confidence_agrees_with_the_integer_model():
    c = PAPER
    frames = texture(c.frames_needed, 40, 48, 0.7, -0.4)
    fx, fl = FlowModel(c).flow(frames), FlowModel(c, "float").flow(frames)
    both = fx.valid & fl.valid
    d = np.abs(fx.confidence[both] - fl.confidence[both])
    assert d.max() <= 2 and np.mean(d == 0) > 0.6
