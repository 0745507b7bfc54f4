"""Tests for ridgeflow.golden.flow.metrics (Barron angular error and friends)."""

import math

import numpy as np
import pytest

from ridgeflow.golden.io.bundled import DATA_DIR
from ridgeflow.golden.io.flo import read_flo
from ridgeflow.golden.flow.metrics import angular_error_deg, endpoint_error, score, yosemite_mask

DATA = DATA_DIR


def _px(*uv):
    """A 1 x N flow field from (u, v) pairs."""
    return np.array([list(uv)], dtype=np.float64)


@pytest.mark.parametrize("est, gt, deg", [
    ((1.0, 0.0), (0.0, 0.0), 45.0),
    ((0.0, 0.0), (0.0, -1.0), 45.0),
    ((1.0, 0.0), (-1.0, 0.0), 90.0),            # dot = -1 + 1 = 0
    ((0.0, 1.0), (1.0, 0.0), 60.0),             # cos = 1 / (sqrt 2 sqrt 2)
    ((1.0, 1.0), (0.0, 0.0), math.degrees(math.acos(1 / math.sqrt(3)))),  # 54.7356
    ((2.0, 0.0), (1.0, 0.0), math.degrees(math.acos(3 / math.sqrt(10)))),  # 18.4349
])
def test_angular_error_hand_computed(est, gt, deg):
    ae = angular_error_deg(_px(est), _px(gt))
    assert ae.shape == (1, 1)
    assert ae[0, 0] == pytest.approx(deg, abs=1e-9)


def test_identical_flow_is_exactly_zero():
    rng = np.random.default_rng(3)
    flow = rng.normal(scale=4.0, size=(20, 30, 2)).astype(np.float32)
    ae = angular_error_deg(flow, flow.copy())
    assert np.all(ae == 0.0)


def test_angular_error_symmetric_and_bounded():
    rng = np.random.default_rng(4)
    a = rng.normal(scale=50.0, size=(10, 10, 2))
    b = rng.normal(scale=50.0, size=(10, 10, 2))
    np.testing.assert_allclose(angular_error_deg(a, b), angular_error_deg(b, a))
    ae = angular_error_deg(a, b)
    assert np.all((ae >= 0) & (ae < 180))


def test_endpoint_error():
    epe = endpoint_error(_px((3.0, 4.0), (1.0, 1.0)), _px((0.0, 0.0), (1.0, 2.0)))
    np.testing.assert_allclose(epe, [[5.0, 1.0]])


def test_shape_mismatch_message():
    with pytest.raises(ValueError, match=r"^flow is 4x3 but ground truth is 5x3$"):
        angular_error_deg(np.zeros((3, 4, 2)), np.zeros((3, 5, 2)))
    with pytest.raises(ValueError, match=r"^flow is 4x3 but ground truth is 4x2$"):
        score(np.zeros((3, 4, 2)), np.zeros((2, 4, 2)))
    with pytest.raises(ValueError, match=r"\(H, W, 2\)"):
        endpoint_error(np.zeros((3, 4)), np.zeros((3, 4)))


def test_score_mean_and_population_std():
    s = score(_px((1.0, 0.0), (1.0, 0.0)), _px((-1.0, 0.0), (1.0, 0.0)))
    assert s["aae_deg"] == pytest.approx(45.0)
    assert s["aae_std_deg"] == pytest.approx(45.0)  # sample std would be 63.6
    assert s["epe_px"] == pytest.approx(1.0)
    assert s["density"] == 1.0 and s["pixels"] == 2
    assert set(s) == {"aae_deg", "aae_std_deg", "epe_px", "density", "pixels"}


def test_score_border_exclusion():
    gt = np.zeros((6, 7, 2))
    flow = np.zeros((6, 7, 2))
    flow[0, :] = flow[-1, :] = flow[:, 0] = flow[:, -1] = (1.0, 0.0)  # wrong on the rim
    flow[1, 1] = (1.0, 0.0)                                           # and one inside
    s0 = score(flow, gt)
    assert s0["pixels"] == 42 and s0["aae_deg"] == pytest.approx(45.0 * 23 / 42)
    s1 = score(flow, gt, border=1)
    assert s1["pixels"] == 4 * 5 and s1["aae_deg"] == pytest.approx(45.0 / 20)
    s2 = score(flow, gt, border=2)
    assert s2["pixels"] == 2 * 3 and s2["aae_deg"] == 0.0
    with pytest.raises(ValueError, match="no pixels"):
        score(flow, gt, border=3)
    with pytest.raises(ValueError, match="border"):
        score(flow, gt, border=-1)


def test_score_unknown_ground_truth_and_mask_excluded():
    gt = np.zeros((3, 3, 2))
    flow = np.zeros((3, 3, 2))
    flow[0, 0] = (1.0, 0.0)
    gt[0, 0] = (1e10, 0.0)        # unknown: excluded although the error is huge
    flow[1, 1] = (1.0, 0.0)
    gt[2, 2] = (np.nan, 0.0)      # non-finite: excluded too
    s = score(flow, gt)
    assert s["pixels"] == 7 and s["aae_deg"] == pytest.approx(45.0 / 7)
    mask = np.ones((3, 3), bool)
    mask[1, 1] = False
    s = score(flow, gt, mask=mask)
    assert s["pixels"] == 6 and s["aae_deg"] == 0.0 and s["epe_px"] == 0.0


def test_score_density_counts_but_does_not_filter():
    gt = np.zeros((2, 2, 2))
    flow = np.zeros((2, 2, 2))
    flow[0, 0] = (1.0, 0.0)
    valid = np.array([[False, True], [True, True]])
    s = score(flow, gt, valid=valid)
    assert s["density"] == pytest.approx(0.75)
    assert s["pixels"] == 4 and s["aae_deg"] == pytest.approx(45.0 / 4)  # invalid one counts
    gt[0, 1] = (1e10, 1e10)  # density is over scored pixels only
    assert score(flow, gt, valid=valid)["density"] == pytest.approx(2 / 3)
    with pytest.raises(ValueError, match="valid is 3x2 but the flow is 2x2"):
        score(flow, gt, valid=np.ones((2, 3), bool))


def test_yosemite_sky_mask():
    gt = read_flo(DATA / "yosemite" / "yos9_gt.flo")
    mask = yosemite_mask(gt)
    assert mask.shape == (252, 316) and mask.dtype == bool
    assert np.count_nonzero(~mask) == 20721
    assert np.all(gt[~mask] == (2.0, 0.0))
    assert not mask[0, 0]   # top-left corner is sky
    assert mask[-1, 0]      # bottom-left is terrain


def test_yosemite_scoring_protocol():
    gt = read_flo(DATA / "yosemite" / "yos9_gt.flo")
    mask = yosemite_mask(gt)
    s = score(gt, gt, mask=mask, border=8)
    inner_sky = np.count_nonzero(~mask[8:-8, 8:-8])
    assert s["pixels"] == 236 * 300 - inner_sky
    assert s["aae_deg"] == 0.0 and s["epe_px"] == 0.0
    # Zero flow: the error of each pixel is atan(|gt|) (gt against (0, 0, 1)).
    z = score(np.zeros_like(gt), gt, mask=mask, border=8)
    keep = np.zeros(mask.shape, bool)
    keep[8:-8, 8:-8] = True
    keep &= mask
    g64 = gt.astype(np.float64)
    mag = np.hypot(g64[..., 0], g64[..., 1])[keep]
    assert z["aae_deg"] == pytest.approx(np.degrees(np.arctan(mag)).mean(), rel=1e-12)
    assert z["epe_px"] == pytest.approx(mag.mean(), rel=1e-12)
