"""Pipeline 2 (ofc) and the flow core (flow) against the golden model."""

import cv2
import numpy as np
import pytest
from amaranth.back import rtlil

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.hdl.flow.pipeline import FlowPipeline
from ridgeflow.hdl.stream.window import vertical_window_read_latency
from ridgeflow.sim.harness.stage_run import run_stage


def moving_texture(n, h, w, du=0.7, dv=-0.4, seed=0):
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (h + 20, w + 20)), (0, 0), 1.2)
    base = (base - base.min()) / np.ptp(base) * 230 + 10
    out = []
    for k in range(n):
        M = np.float32([[1, 0, du * k - 10], [0, 1, dv * k - 10]])
        out.append(np.clip(cv2.warpAffine(base, M, (w, h)), 0, 255).astype(np.uint8))
    return out


@pytest.mark.parametrize("cfg,stall", [("paper", 0.0), ("paper", 0.3), ("algorithm1", 0.3)])
def test_ofc_matches_golden(cfg, stall):
    frames = moving_texture(7, 18, 28)
    r, _ = run_stage("ofc", frames, CONFIGS[cfg], stall=stall, seed=2)
    assert r["mismatches"] == 0, r["first_mismatches"]
    assert r["frames"] >= 1
    if stall == 0:
        assert r["input_stall_cycles"] == 0


def test_ofc_one_read_register():
    # the Virtex builds' windows (one line-buffer read register): the same flow
    frames = moving_texture(7, 18, 28, seed=5)
    with vertical_window_read_latency(1):
        r, _ = run_stage("ofc", frames, CONFIGS["paper"], stall=0.3, seed=6)
    assert r["mismatches"] == 0, r["first_mismatches"]
    assert r["frames"] >= 1


def test_ofc_with_numpy_derivative_store():
    frames = moving_texture(7, 10, 27, seed=3)
    r, _ = run_stage("ofc", frames, CONFIGS["paper"], stall=0.3, seed=4, store="external")
    assert r["mismatches"] == 0 and r["frames"] == 1


@pytest.mark.parametrize("cfg", ["paper", "improved"])
def test_only_variable_multiplies(cfg):
    """The six tensor products and the solution's 15 products (without the ridge the
    RSS products are elaborated but unused); every mask tap (temporal, spatial,
    tensor, velocity) and the ridge term's constant are shifts and adds."""
    text = rtlil.convert(FlowPipeline(CONFIGS[cfg], 32, 16))
    assert text.count("cell $mul ") == 6 + 15
