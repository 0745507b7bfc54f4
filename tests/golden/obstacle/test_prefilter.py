"""The obstacle pre-filter of ``v``: the flow core's velocity smoothing, bit for bit, on one channel."""

import numpy as np
import pytest

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.golden.obstacle.prefilter import parse_prefilter, prefilter_shift, prefilter_v


def test_the_flow_cores_velocity_smoothing_bit_for_bit():
    # The paper core's raw v is s4.6 and its output s4.8 (shift 4); the pre-filter takes and
    # gives s4.8 (shift 6): on raw v << 2 the two roundings are the same integer.
    cfg = CONFIGS["paper"]
    rng = np.random.default_rng(3)
    frames = [rng.integers(0, 256, (24, 32)).astype(np.uint8) for _ in range(7)]
    st = FlowModel(cfg, "fixed").flow(frames)
    raw_v = np.asarray(st.raw)[..., 1].astype(np.int64)
    v = prefilter_v(raw_v << 2, cfg.velocity_taps)
    assert np.array_equal(v, st.flow[..., 1])
    assert np.any(raw_v << 2 != v)


def test_edges_replicated_and_rounding():
    v = np.zeros((5, 6), np.int64)
    v[:, 0] = 64
    out = prefilter_v(v, (1, 2, 1))
    # column 0 sees (64, 64, 0) along x: (64 + 128) / 4 = 48; column 1 (64, 0, 0): 16
    assert out[:, 0].tolist() == [48] * 5 and out[:, 1].tolist() == [16] * 5
    assert out[:, 2:].max() == 0
    half = prefilter_v(np.array([[0, 2, 0]]), (1, 2, 1))
    assert half.tolist() == [[1, 1, 1]]      # 0.5, 1.0 and 0.5: halves round up
    neg = prefilter_v(np.array([[0, -2, 0]]), (1, 2, 1))
    assert neg.tolist() == [[0, -1, 0]]      # -0.5 rounds up to 0, -1.0 stays


def test_masks_and_errors():
    assert parse_prefilter("1,1,1,2,1,1,1") == (1, 1, 1, 2, 1, 1, 1)
    assert prefilter_shift((1,)) == 0 and prefilter_shift((1, 2, 1)) == 4
    for text, message in [("1,2", "an odd number of taps, 1 to 15, not 2"),
                          ("1,x,1", "integers separated by commas, not '1,x,1'"),
                          ("1,3,1", "must sum to a power of two, not 5"),
                          ("1,-2,1", "integers >= 0"),
                          (",".join(["1"] * 17), "not 17")]:
        with pytest.raises(ValueError, match=message):
            parse_prefilter(text)
    with pytest.raises(ValueError, match="2-D integer array"):
        prefilter_v(np.zeros((2, 3)), (1,))


@pytest.mark.parametrize("taps", [(1, 1, 1, 2, 1, 1, 1), (1, 2, 1), (2, 2, 2, 4, 4, 4, 4, 4, 2, 2, 2)])
def test_the_order_of_the_passes_does_not_matter(taps):
    # The hardware sums along y first (its line buffer then holds the 13-bit input): with
    # exact sums, edges replicated along each axis and one rounding, the result is the same.
    from ridgeflow.golden.fixedpoint import round_shift
    from ridgeflow.golden.flow.filters import fir_axis
    rng = np.random.default_rng(len(taps))
    for shape in [(9, 13), (1, 5), (4, 1), (30, 40)]:
        v = rng.integers(-2048, 2048, shape).astype(np.int64)
        v[0, 0], v[-1, -1] = -2048, 2047
        y_first = round_shift(fir_axis(fir_axis(v, taps, 0), taps, 1), prefilter_shift(taps))
        assert np.array_equal(prefilter_v(v, taps), y_first)
