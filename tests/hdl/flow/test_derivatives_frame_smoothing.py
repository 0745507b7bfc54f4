"""Pipeline 1 (der stage top) of ``lownoise``: the raw frames smoothed over time by
[1 2 2 2 1] before the spatial derivatives, gt over 9 frames, 11-bit derivatives;
against the integer model's derivative sets, bit for bit."""

import numpy as np
import pytest
from amaranth.back import rtlil

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.hdl.flow.derivatives import Derivatives, derivative_layout, smoothed_shape
from ridgeflow.hdl.flow.stage_tops import build_stage, output_centre_offset, startup_frames
from ridgeflow.sim.harness.stage_run import run_stage

LOW = CONFIGS["lownoise"]


def frames_random(rng, n, h, w):
    return [rng.integers(0, 256, (h, w)).astype(np.uint8) for _ in range(n)]


def test_shapes_and_windows():
    from amaranth.hdl import signed, unsigned
    assert derivative_layout(LOW).members == {"gx": signed(11), "gy": signed(11),
                                              "gt": signed(11)}
    for name in ("paper", "improved"):
        assert derivative_layout(CONFIGS[name]) == derivative_layout()
        assert smoothed_shape(CONFIGS[name]) == unsigned(8)
    assert smoothed_shape(LOW) == unsigned(11)                 # 255 x 8 = 2040
    assert Derivatives(LOW, 16, 8).frames == 9
    assert startup_frames("der", LOW) == 8 and output_centre_offset("der", LOW) == 4


@pytest.mark.parametrize("stall", [0.0, 0.3])
def test_der_random_frames(stall):
    rng = np.random.default_rng(3)
    frames = frames_random(rng, 11, 7, 9)
    r, _ = run_stage("der", frames, LOW, stall=stall, seed=4)
    assert r["frames"] == 3 and r["mismatches"] == 0, r["first_mismatches"]
    if stall == 0:
        assert r["input_stall_cycles"] == 0 and r["pixels_per_clock"] > 0.99


def _edge_sequences(h=6, w=8):
    """Quadrants constant over time (gx, gy of the smoothed frame 2040 x 119 / 128, far
    beyond +-1016, in both signs), and a checkerboard of pixels that are 255 in the
    frames of gt's positive taps (0, 5, 6, 7) and 0 in the others, or the reverse (gt
    at its extremes, (17 + 102 + 238 + 102) x 255 / 128 = +-914)."""
    y, x = np.indices((h, w))
    quad = (((x >= w // 2) ^ (y >= h // 2)) * 255).astype(np.uint8)
    yield [quad] * 10
    checker = (x + y) % 2 == 1
    full = [k in (0, 5, 6, 7) for k in range(9)] + [True]
    yield [np.where(checker == f, 255, 0).astype(np.uint8) for f in full]


def test_der_edge_cases_saturate():
    seen = []
    for frames in _edge_sequences():
        r, _ = run_stage("der", frames, LOW, stall=0.2, seed=1)
        assert r["frames"] == 2 and r["mismatches"] == 0, r["first_mismatches"]
        seen.append(np.stack(list(FlowModel(LOW).derivative_sets(frames).values())))
    # the frames compared reach the derivative's saturation, and gt its extremes
    assert seen[0][..., :2].max() == 1016 and seen[0][..., :2].min() == -1016
    assert seen[1][..., 2].max() == 914 and seen[1][..., 2].min() == -914


def test_der_with_numpy_frame_store_model_equals_on_chip_store():
    rng = np.random.default_rng(9)
    frames = frames_random(rng, 10, 5, 8)
    a, got_a = run_stage("der", frames, LOW, stall=0.3, seed=2, store="external")
    b, got_b = run_stage("der", frames, LOW, stall=0.3, seed=2)
    assert a["mismatches"] == 0 and b["mismatches"] == 0 and a["frames"] == 2
    assert all((got_a[n] == got_b[n]).all() for n in range(8, 10))


def test_no_multiplier_cells():
    """The smoothing [1 2 2 2 1], the gt mask (17 -102 -238 -102 0 102 238 102 -17) and
    the derivative mask are shifts and adds."""
    assert "cell $mul " not in rtlil.convert(build_stage("der", LOW, 16, 8, "external"))
