"""Pipeline 1 (der stage top) against the golden derivative sets."""

import numpy as np
import pytest
from amaranth.back import rtlil

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.hdl.flow.derivatives import Derivatives
from ridgeflow.sim.harness.stage_run import run_stage


def frames_random(rng, n, h, w):
    return [rng.integers(0, 256, (h, w)).astype(np.uint8) for _ in range(n)]


@pytest.mark.parametrize("stall", [0.0, 0.3])
def test_der_random_frames(stall):
    rng = np.random.default_rng(2)
    frames = frames_random(rng, 6, 7, 9)
    r, _ = run_stage("der", frames, CONFIGS["paper"], stall=stall, seed=5)
    assert r["frames"] == 2 and r["mismatches"] == 0, r["first_mismatches"]
    if stall == 0:
        assert r["input_stall_cycles"] == 0 and r["pixels_per_clock"] > 0.99


def test_der_edge_cases_saturate():
    h, w = 6, 8
    checker = (np.indices((h, w)).sum(0) % 2 * 255).astype(np.uint8)
    frames = [np.zeros((h, w), np.uint8), np.full((h, w), 255, np.uint8),
              checker, 255 - checker, checker, np.zeros((h, w), np.uint8)]
    cfg = CONFIGS["paper"]
    r, _ = run_stage("der", frames, cfg, stall=0.2, seed=1)
    assert r["frames"] == 2 and r["mismatches"] == 0, r["first_mismatches"]
    # the frames compared do reach the derivative's saturation, in both signs
    d = np.concatenate([v.ravel() for v in FlowModel(cfg).derivative_sets(frames).values()])
    assert d.max() == 127 and d.min() == -127


def test_der_with_numpy_frame_store_model_equals_on_chip_store():
    rng = np.random.default_rng(8)
    frames = frames_random(rng, 6, 6, 10)
    a, got_a = run_stage("der", frames, CONFIGS["paper"], stall=0.3, seed=1, store="external")
    b, got_b = run_stage("der", frames, CONFIGS["paper"], stall=0.3, seed=1)
    assert a["mismatches"] == 0 and b["mismatches"] == 0
    assert all((got_a[n] == got_b[n]).all() for n in range(4, 6))


@pytest.mark.parametrize("cfg", ["paper", "improved"])
def test_no_multiplier_cells(cfg):
    """The derivative taps (paper: +-1, +-8; improved: +-17, +-136) are shifts and adds."""
    assert "cell $mul " not in rtlil.convert(Derivatives(CONFIGS[cfg], 16, 8))
