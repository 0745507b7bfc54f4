"""The per-pixel confidence in the flow core, bit for bit against the integer model:
from the ridge stage and through the whole flow stage, with stalls."""

import shutil

import cv2
import numpy as np
import pytest

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.golden.flow.ridge import ridge_flow_fixed
from ridgeflow.hdl.flow.pipeline import flow_layout
from ridgeflow.hdl.flow.ridge import RidgeFlow, min_width, raw_flow_layout
from ridgeflow.hdl.flow.stage_tops import output_centre_offset
from ridgeflow.sim.harness.expected import (FLOW_CONFIDENCE_BITS, decode_confidence,
                                            flow_words)
from ridgeflow.sim.harness.pysim_stream import frames_to_payloads, payloads_to_frames, run_stream
from ridgeflow.sim.harness.stage_run import run_stage
from ridgeflow.sim.payload_codec import fields


def texture(n, h, w, du, dv, seed=1, blur=2.0):
    """A random texture translating by (du, dv) px/frame (oldest first), its contrast
    falling from left to right (a spread of confidences)."""
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (h + 100, w + 100)), (0, 0), blur)
    base = (base - base.min()) / np.ptp(base) * 230 + 10
    ramp = np.linspace(1.0, 0.05, w)[None, :]
    return [np.clip(128 + (cv2.warpAffine(base, np.float32([[1, 0, du * k - 50],
                                                             [0, 1, dv * k - 50]]), (w, h))
                           - 128) * ramp, 0, 255).astype(np.uint8) for k in range(n)]


def random_tensor(rng, h, w, cfg):
    """Sums of two rank-one tensors of random gradients: well and ill conditioned,
    flat, weak, and saturated ones."""
    t = 0
    for _ in range(2):
        g = rng.integers(-300, 300, (h, w, 3))
        g[rng.random((h, w)) < 0.15] = 0
        g[rng.random((h, w)) < 0.3] //= 40
        t = t + np.stack([g[..., a] * g[..., b] for a, b in
                          ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))], -1) // 8
    sat = rng.random((h, w)) < 0.05
    t[sat] = rng.choice([-32768, 32764], (int(sat.sum()), 6))
    t[..., :3] = np.abs(t[..., :3])
    lo, hi = -(1 << (cfg.tensor_bits_y - 1)), (1 << (cfg.tensor_bits_y - 1)) - 1
    return np.clip(t, lo, hi)


def test_the_code_is_bits_37_to_34_of_the_flow_word():
    cfg = CONFIGS["paper"]
    assert fields(flow_layout(cfg))["confidence"] == (34, 4, False)
    assert FLOW_CONFIDENCE_BITS == (34, 4)
    assert "confidence" not in raw_flow_layout(cfg, clamped=True).members
    assert fields(raw_flow_layout(cfg, confidence=True))["confidence"][1:] == (4, False)


@pytest.mark.parametrize("cfg_name,stall", [("paper", 0.3), ("improved", 0.0)])
def test_ridge_confidence_matches_golden(cfg_name, stall):
    cfg = CONFIGS[cfg_name]
    rng = np.random.default_rng(9)
    w = min_width(cfg) + 2
    frames = [random_tensor(rng, 5, w, cfg), random_tensor(rng, 4, w, cfg)]
    dut = RidgeFlow(cfg, max_width=w, max_height=5, clamped=True, confidence=True)
    payloads, side = frames_to_payloads([f.tolist() for f in frames],
                                        width=dut.width, height=dut.height)
    got = payloads_to_frames(run_stream(dut, payloads, len(payloads), stall, stall, 5,
                                        sideband=side))
    codes = []
    for T, g in zip(frames, got):
        r = ridge_flow_fixed(T, cfg)
        want = [[{"u": int(r.raw[y, x, 0]), "v": int(r.raw[y, x, 1]),
                  "valid": int(r.valid[y, x]), "clamped": int(r.clamped[y, x]),
                  "confidence": int(r.confidence[y, x])}
                 for x in range(T.shape[1])] for y in range(T.shape[0])]
        assert g == want
        codes.append(r.confidence.ravel())
    codes = np.concatenate(codes)
    assert (codes == 0).any() and (codes == 1).any() and (codes == 15).any()
    assert len(np.unique(codes)) >= 8


@pytest.mark.parametrize("cfg_name,motion,stall", [
    ("paper", (1.3, -0.6), 0.3),
    ("improved", (-0.8, 0.5), 0.2),
])
def test_flow_stage_confidence_bit_exact(cfg_name, motion, stall):
    """The flow stage (frame stores, derivatives, flow pipeline) in Amaranth's simulator
    with stalls: every word, bits 37:34 included, as the model."""
    cfg = CONFIGS[cfg_name]
    h, w = (20, 30) if cfg.border <= 8 else (34, 40)
    frames = texture(cfg.frames_needed + 1, h, w, *motion)
    r, got = run_stage("flow", frames, cfg, stall=stall, seed=5)
    assert r["mismatches"] == 0, r["first_mismatches"]
    assert r["frames"] == 2
    for centre, st in FlowModel(cfg).run(frames):
        n = centre + output_centre_offset("flow", cfg)
        conf = decode_confidence(got[n], cfg)
        assert (conf == st.confidence).all()
        assert (conf[~st.valid] == 0).all() and (conf[st.valid] >= 1).all()
        assert len(np.unique(conf[st.valid])) >= 3, np.unique(conf[st.valid])


def test_a_wrong_confidence_is_a_mismatch():
    """The stage comparison counts words whose confidence alone differs."""
    from ridgeflow.sim.harness.expected import compare_frames
    cfg = CONFIGS["paper"]
    st = FlowModel(cfg).flow(texture(cfg.frames_needed, 20, 30, 1.0, 0.0))
    good = flow_words(st, cfg)
    bad = good.copy()
    y, x = np.argwhere(st.valid)[0]
    bad[y, x] ^= np.uint64(1 << 35)
    assert compare_frames({0: good}, {0: good})[0] == 0
    assert compare_frames({0: bad}, {0: good})[0] == 1


@pytest.mark.skipif(shutil.which("verilator") is None, reason="verilator is not installed")
def test_flow_stage_confidence_in_verilator():
    """The exported flow stage in Verilator through the stage harness, with stalls: a
    bigger frame than Amaranth's simulator takes, every word as the model."""
    cfg = CONFIGS["paper"]
    frames = texture(cfg.frames_needed + 1, 48, 64, 1.1, 0.4, seed=3)
    r, got = run_stage("flow", frames, cfg, backend="verilator", stall=0.25, seed=2)
    assert r["mismatches"] == 0, r["first_mismatches"]
    assert r["frames"] == 2
    for centre, st in FlowModel(cfg).run(frames):
        conf = decode_confidence(got[centre + output_centre_offset("flow", cfg)], cfg)
        assert (conf == st.confidence).all() and len(np.unique(conf[st.valid])) >= 4
