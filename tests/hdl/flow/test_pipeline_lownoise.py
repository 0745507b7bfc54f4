"""Pipeline 2 (ofc) and the flow core (flow) of ``lownoise``: one 11-bit derivative set
straight from DER into OFC (temporal mask (1,), the identity), against the integer
model, bit for bit."""

import numpy as np
import pytest
from amaranth.back import rtlil
from amaranth.hdl import signed

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.hdl.flow.pipeline import FlowPipeline, input_layout
from ridgeflow.hdl.flow.stage_tops import build_stage, output_centre_offset, startup_frames
from ridgeflow.sim.harness.stage_run import run_stage

LOW = CONFIGS["lownoise"]


def moving_texture(n, h, w, du=0.7, dv=-0.4, seed=0):
    """``n`` frames of a smooth random texture translating by (du, dv) px per frame."""
    import cv2
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (h + 20, w + 20)), (0, 0), 1.2)
    base = (base - base.min()) / np.ptp(base) * 230 + 10
    out = []
    for k in range(n):
        M = np.float32([[1, 0, du * k - 10], [0, 1, dv * k - 10]])
        out.append(np.clip(cv2.warpAffine(base, M, (w, h)), 0, 255).astype(np.uint8))
    return out


def test_one_derivative_set_in():
    assert input_layout(LOW).members == {"gx": signed(11), "gy": signed(11), "gt": signed(11)}
    # no derivative store: the flow core is the frame store, DER and OFC
    top = build_stage("flow", LOW, 32, 16)
    assert [name for name, _ in top._blocks] == ["frames", "der", "ofc"]
    assert startup_frames("flow", LOW) == 8 and output_centre_offset("flow", LOW) == 4
    assert startup_frames("ofc", LOW) == 0 and output_centre_offset("ofc", LOW) == 0


@pytest.mark.parametrize("stall", [0.0, 0.3])
def test_ofc_matches_golden(stall):
    frames = moving_texture(10, 18, 28, seed=7)
    r, _ = run_stage("ofc", frames, LOW, stall=stall, seed=3)
    assert r["mismatches"] == 0, r["first_mismatches"]
    assert r["frames"] == 2
    if stall == 0:
        assert r["input_stall_cycles"] == 0


def test_ofc_reaches_the_derivative_range():
    """Derivatives beyond a byte reach OFC (what 8-bit inputs would cut)."""
    frames = moving_texture(9, 18, 28, seed=7)
    d = FlowModel(LOW).derivative_sets(frames)[4]
    assert np.abs(d).max() > 127


def test_flow_core_matches_golden():
    frames = moving_texture(10, 18, 30, du=0.5, dv=0.3, seed=11)
    r, _ = run_stage("flow", frames, LOW, stall=0.2, seed=5)
    assert r["mismatches"] == 0, r["first_mismatches"]
    assert r["frames"] == 2
    # the words compared carry the motion (all of this frame is border: valid is 0)
    for _, st in FlowModel(LOW).run(frames):
        med = np.median(st.flow_px.reshape(-1, 2), axis=0)
        assert abs(med[0] - 0.5) < 0.05 and abs(med[1] - 0.3) < 0.05


def test_only_variable_multiplies():
    """Six tensor products and the solution's 15: the temporal stage is no multiply."""
    assert rtlil.convert(FlowPipeline(LOW, 32, 16)).count("cell $mul ") == 6 + 15
