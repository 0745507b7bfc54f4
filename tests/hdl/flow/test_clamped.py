"""The range guard in the flow core: the per-pixel ``clamped`` flag, bit for bit against
the integer model, from the ridge stage and through the whole flow stage, with stalls."""

import cv2
import numpy as np
import pytest

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.golden.flow.ridge import ridge_flow_fixed
from ridgeflow.hdl.flow.pipeline import flow_layout
from ridgeflow.hdl.flow.ridge import RidgeFlow, min_width, raw_flow_layout
from ridgeflow.hdl.flow.stage_tops import output_centre_offset
from ridgeflow.sim.harness.expected import FLOW_CLAMPED_BIT, decode_clamped, flow_words
from ridgeflow.sim.harness.pysim_stream import frames_to_payloads, payloads_to_frames, run_stream
from ridgeflow.sim.harness.stage_run import run_stage
from ridgeflow.sim.payload_codec import fields


def fast_texture(n, h, w, du, dv, seed=1, blur=6.0):
    """A smooth random texture translating by (du, dv) px/frame (oldest first)."""
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (h + 200, w + 200)), (0, 0), blur)
    base = (base - base.min()) / np.ptp(base) * 230 + 10
    return [np.clip(cv2.warpAffine(base, np.float32([[1, 0, du * k - 100],
                                                      [0, 1, dv * k - 100]]), (w, h)),
                    0, 255).astype(np.uint8) for k in range(n)]


def random_tensor(rng, h, w, cfg):
    """Tensors of random gradients (many beyond the clamp range), flat and saturated ones."""
    g = rng.integers(-300, 300, (h, w, 3))
    g[rng.random((h, w)) < 0.15] = 0
    g[rng.random((h, w)) < 0.3] //= 40
    t = np.stack([g[..., a] * g[..., b] for a, b in
                  ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))], -1) // 4
    sat = rng.random((h, w)) < 0.05
    t[sat] = rng.choice([-32768, 32764], (int(sat.sum()), 6))
    t[..., :3] = np.abs(t[..., :3])
    lo, hi = -(1 << (cfg.tensor_bits_y - 1)), (1 << (cfg.tensor_bits_y - 1)) - 1
    return np.clip(t, lo, hi)


def test_the_flag_is_bit_33_of_the_flow_word():
    cfg = CONFIGS["paper"]
    assert fields(flow_layout(cfg))["clamped"] == (FLOW_CLAMPED_BIT, 1, False) == (33, 1, False)
    assert fields(flow_layout(cfg))["valid"][0] == 32
    assert "clamped" not in raw_flow_layout(cfg).members
    assert "clamped" in raw_flow_layout(cfg, clamped=True).members


@pytest.mark.parametrize("cfg_name,stall", [("paper", 0.3), ("algorithm1", 0.0)])
def test_ridge_clamped_flag_matches_golden(cfg_name, stall):
    cfg = CONFIGS[cfg_name]
    rng = np.random.default_rng(8)
    w = min_width(cfg) + 2
    frames = [random_tensor(rng, 5, w, cfg), random_tensor(rng, 4, w, cfg)]
    dut = RidgeFlow(cfg, max_width=w, max_height=5, clamped=True)
    payloads, side = frames_to_payloads([f.tolist() for f in frames],
                                        width=dut.width, height=dut.height)
    got = payloads_to_frames(run_stream(dut, payloads, len(payloads), stall, stall, 5,
                                        sideband=side))
    flagged = 0
    for T, g in zip(frames, got):
        r = ridge_flow_fixed(T, cfg)
        want = [[{"u": int(r.raw[y, x, 0]), "v": int(r.raw[y, x, 1]),
                  "valid": int(r.valid[y, x]), "clamped": int(r.clamped[y, x])}
                 for x in range(T.shape[1])] for y in range(T.shape[0])]
        assert g == want
        flagged += int(r.clamped.sum())
    assert 0 < flagged < sum(f.shape[0] * f.shape[1] for f in frames)


@pytest.mark.parametrize("cfg_name,motion,stall", [
    ("paper", (11.0, 0.0), 0.3),
    ("paper", (-3.0, -10.0), 0.0),
])
def test_flow_stage_clamped_flags_bit_exact(cfg_name, motion, stall):
    """A texture moving 10-11 px/frame through the flow stage (frame stores, derivatives,
    flow pipeline) in Amaranth's simulator: every word, bit 33 included, as the model."""
    cfg = CONFIGS[cfg_name]
    frames = fast_texture(cfg.frames_needed + 1, 14, 30, *motion)
    r, got = run_stage("flow", frames, cfg, stall=stall, seed=4)
    assert r["mismatches"] == 0, r["first_mismatches"]
    assert r["frames"] == 2
    model = FlowModel(cfg)
    for centre, st in model.run(frames):
        n = centre + output_centre_offset("flow", cfg)
        assert (got[n] == flow_words(st, cfg)).all()
        assert (decode_clamped(got[n], cfg) == st.clamped).all()
        assert 0.05 < st.clamped_share < 1.0, st.clamped_share
