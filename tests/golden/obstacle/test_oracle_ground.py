"""The oracle-ground diagnostic: its fit on exact ground-plane flow, its decision, its errors."""

import numpy as np
import pytest

from ridgeflow.golden.obstacle.model import Camera, FloatObstacleModel, ObstacleParams
from ridgeflow.golden.obstacle.oracle_ground import OracleGroundDetector

W, H = 64, 48
CAM = Camera(focal_px=60.0, cx=31.5, cy=23.5, height_m=0.4, pitch_deg=15.0)
# without the pre-filter: it smooths the floor's quadratic profile, which the fit then
# does not match exactly
SMALL = ObstacleParams(spatial_size=3, spatial_width=3, spatial_min=5, prefilter_taps=(1,))


def ground(speed=0.01, yaw=0.004):
    g, rot = CAM.ground_flow(W, H, speed, yaw)
    return g + rot


def test_exact_floor_is_fitted_exactly_and_gives_nothing():
    v = ground()
    valid = np.ones((H, W), bool)
    det = OracleGroundDetector(CAM, W, H, SMALL)
    fr = det.step(v, valid, np.zeros((H, W), bool))
    s = CAM.s_rows(H)
    g = np.where(s > 0, 0.01 / (CAM.focal_px * CAM.height_m) * s * s, 0.0)
    assert np.allclose(fr.rows["offset"], g, atol=1e-12)
    assert np.allclose(fr.rows["slope"], -(0.004 / CAM.focal_px) * s, atol=1e-15)
    assert fr.yaw_rad_per_frame == pytest.approx(0.004, abs=1e-12)
    assert np.allclose(fr.rows["noise"], 0.0, atol=1e-12)
    assert not fr.candidates.any() and not fr.mask.any()


def test_an_obstacle_left_out_of_the_fit_is_found_exactly():
    v = ground(yaw=0.0)
    box = np.zeros((H, W), bool)
    box[30:40, 6:58] = True                  # wider than 3/4 of the row
    v = v + np.where(box, 0.3, 0.0)          # nearer than the floor: more flow
    valid = np.ones((H, W), bool)
    fr = OracleGroundDetector(CAM, W, H, SMALL).step(v, valid, box)
    # the floor's fit ignores the box: no residual outside it, the box's 0.3 px/frame inside
    assert np.allclose(fr.residual[~box & (CAM.s_rows(H)[:, None] > 4)], 0.0, atol=1e-12)
    assert np.array_equal(fr.candidates, box & fr.rows["enabled"][:, None]
                          & (0.3 > 0.5 * fr.rows["norm"][:, None]))
    assert fr.candidates[box].all()
    # the design's detector on the same frame fits the box into its rows' offsets (too
    # few floor pixels to trust: its first rows re-acquire from every valid pixel, and the
    # rows below take the box for the floor)
    model = FloatObstacleModel(CAM, W, H, SMALL).step(v, valid)
    assert model.rows["reacquired"][30] and model.candidates[box].sum() < fr.candidates[box].sum()


def test_parallax_rule_and_rows_without_reference_pixels():
    v = ground() + 0.5                        # far above every floor row's small offset
    valid = np.ones((H, W), bool)
    obstacle = np.zeros((H, W), bool)
    obstacle[40] = True                       # a row with no reference pixel
    fr = OracleGroundDetector(CAM, W, H, SMALL).step(v, valid, obstacle)
    assert not fr.rows["enabled"][40] and fr.rows["n_reference"][40] == 0
    assert not fr.candidates[40].any()
    never = OracleGroundDetector(CAM, W, H, ObstacleParams(
        spatial_size=3, spatial_width=3, spatial_min=5, no_floor_rows="never"))
    s = CAM.s_rows(H)
    assert not never.step(v, valid, obstacle).rows["enabled"][s <= 4].any()


def test_bad_inputs():
    det = OracleGroundDetector(CAM, W, H)
    ok = np.ones((H, W), bool)
    with pytest.raises(ValueError, match="^the obstacle mask must be 64x48, got 64x47$"):
        det.step(np.zeros((H, W)), ok, np.zeros((H - 1, W), bool))
    with pytest.raises(ValueError, match="^flow plane and valid must be 64x48"):
        det.step(np.zeros((H, W - 1)), ok, np.zeros((H, W), bool))
