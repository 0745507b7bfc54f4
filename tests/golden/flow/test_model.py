"""The integer golden model: limits of every rounding and saturation, degenerate
inputs, agreement with the float reference."""

import numpy as np
import pytest

from ridgeflow.golden.flow.arith import IntegerArithmetic
from ridgeflow.golden.flow.config import CONFIGS, FlowConfig, get_config
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.golden.flow.ridge import divide_clamp, ridge_flow_fixed
from ridgeflow.golden.flow.stages import (derivative_set, spatial_smooth, temporal_smooth,
                           tensor_products, tensor_smooth, velocity_smooth)

PAPER = CONFIGS["paper"]


def ar(cfg=PAPER):
    return IntegerArithmetic(cfg)


def const(v, shape=(6, 9)):
    return np.full(shape, v, np.uint8)


# -- derivatives -------------------------------------------------------------
def test_derivative_rounds_half_up():
    # One column of the centre frame differs: gx sums 8*a - ... pick sums 4, -4, 12, -12.
    cases = {4: 1, -4: 0, 12: 2, -12: -1, 3: 0, -5: -1}
    for s, want in cases.items():
        # gt = F(t-4) - 8 F(t-3) + 8 F(t-1) - F(t): choose F(t-4) = s (>= 0) or F(t) = -s.
        f = [const(0) for _ in range(5)]
        if s >= 0:
            f[0] = const(s)
        else:
            f[4] = const(-s)
        d = derivative_set(f, PAPER, ar())
        assert (d[..., 2] == want).all(), (s, d[0, 0])
        assert (d[..., :2] == 0).all()


def test_derivative_saturates_at_127_both_signs():
    f = [const(0), const(0), const(0), const(255), const(0)]   # gt = 8*255/8 = 255
    d = derivative_set(f, PAPER, ar())
    assert (d[..., 2] == 127).all()
    f = [const(0), const(255), const(0), const(0), const(0)]   # gt = -255
    assert (derivative_set(f, PAPER, ar())[..., 2] == -127).all()
    # Largest sum: 255 - 8*0 + 8*255 - 0 = 2295 -> 287 -> 127.
    f = [const(255), const(0), const(0), const(255), const(0)]
    assert (derivative_set(f, PAPER, ar())[..., 2] == 127).all()


def test_derivative_edge_replication():
    row = np.array([10, 20, 30, 40, 50, 60], np.uint8)
    img = np.tile(row, (5, 1))
    d = derivative_set([img] * 5, PAPER, ar())
    ext = np.concatenate([[10, 10], row.astype(int), [60, 60]])
    want = [(ext[x] - 8 * ext[x + 1] + 8 * ext[x + 3] - ext[x + 4] + 4) >> 3 for x in range(6)]
    assert d[0, :, 0].tolist() == want
    assert (d[..., 1] == 0).all() and (d[..., 2] == 0).all()


# -- pipeline 2 stages ---------------------------------------------------------
def test_temporal_saturates_to_9_bits():
    hi = np.full((4, 4, 3), 127)
    assert (temporal_smooth([hi] * 3, PAPER, ar()) == 255).all()
    assert (temporal_smooth([-hi] * 3, PAPER, ar()) == -256).all()
    mid = np.full((4, 4, 3), 63)
    assert (temporal_smooth([mid] * 3, PAPER, ar()) == 252).all()


def test_algorithm1_temporal_is_0_4_0_and_saturates_above_64():
    cfg = CONFIGS["algorithm1"]
    assert cfg.frames_needed == 5 and cfg.derivative_sets == 1
    d = np.array([[[63, 64, -64]]])
    assert temporal_smooth([d], cfg, ar(cfg)).tolist() == [[[252, 255, -256]]]


def test_spatial_passes_reach_their_proven_extremes_without_clipping():
    g = np.full((6, 7, 3), 255)
    sx, sy = spatial_smooth(g, PAPER, ar())
    assert (sx == 1020).all() and (sy == 4080).all()
    sx, sy = spatial_smooth(-g - 1, PAPER, ar())
    assert (sx == -1024).all() and (sy == -4096).all()


def test_spatial_rounding_half_up():
    g = np.zeros((5, 5, 3), np.int64)
    g[:, 2, 0] = 2          # centre tap 4*2 = 8 -> 2 ; neighbours 3*2 = 6 -> (6+2)>>2 = 2
    g[:, 2, 1] = -1         # -4 -> -1 ; -3 -> (-3+2)>>2 = -1
    sx, _ = spatial_smooth(g, PAPER, ar())
    assert sx[0, :, 0].tolist() == [2, 2, 2, 2, 2]
    assert sx[0, :, 1].tolist() == [-1, -1, -1, -1, -1]
    g[:, 2, 2] = 1          # centre 4 -> 1; neighbours 3 -> (3+2)>>2 = 1; x=0: 1*3->1
    assert spatial_smooth(g, PAPER, ar())[0][0, :, 2].tolist() == [1, 1, 1, 1, 1]


def test_products_saturate_to_14_bits():
    s = np.zeros((1, 3, 3), np.int64)
    s[0, 0] = [4080, 4080, 4080]     # squares 16256 -> 8191
    s[0, 1] = [4080, -4096, 100]     # cross -16320 -> -8192
    s[0, 2] = [90, 91, -92]          # small: exact rounding
    p = tensor_products(s, PAPER, ar())
    assert p[0, 0].tolist() == [8191] * 6
    assert p[0, 1, 3] == -8192 and p[0, 1, 1] == 8191
    want = [(a * b + 512) >> 10 for a, b in ((90, 90), (91, 91), (92, 92), (90, 91),
                                              (90, -92), (91, -92))]
    assert p[0, 2].tolist() == want


def test_tensor_passes_fit_their_widths_at_the_extremes():
    p = np.full((4, 4, 6), 8191)
    p[..., 3:] = -8192
    tx, t = tensor_smooth(p, PAPER, ar())
    assert (tx[..., 0] == 16382).all() and (t[..., 0] == 32764).all()
    assert (tx[..., 3] == -16384).all() and (t[..., 3] == -32768).all()


def test_proven_unclippable_saturators_are_the_spec_ones():
    clip = PAPER.can_clip
    assert clip["derivative"] and clip["temporal"] and clip["product"]
    assert not any(clip[k] for k in ("spatial_x", "spatial_y", "tensor_x", "tensor_y"))


def test_saturations_that_cannot_clip_never_do_on_extreme_frames():
    rng = np.random.default_rng(1)
    model = FlowModel("paper")
    checker = (np.indices((24, 32)).sum(0) % 2 * 255).astype(np.uint8)
    frames = [rng.choice([0, 255], (24, 32)).astype(np.uint8) for _ in range(7)]
    for seq in (frames, [checker, 255 - checker] * 3 + [checker]):
        st = model.flow(seq)
        assert st.saturation["derivative"] > 0          # the ones that can clip do
        for name in ("spatial_x", "spatial_y", "tensor_x", "tensor_y"):
            assert st.saturation[name] == 0


def test_unclippable_saturator_raises_if_the_proof_were_wrong():
    a = ar()
    with pytest.raises(AssertionError, match="proven unable to clip"):
        a.saturate(np.array([5000]), 11, "spatial_x")


# -- ridge and division ------------------------------------------------------
def test_divider_rounds_and_clamps_at_minus_8_and_7():
    f = PAPER.flow_frac_bits
    n = np.array([1, -1, 3, 100, -100, 10**9, -10**9, 7 * 64, -8 * 64 - 1, 0])
    d = np.array([64 * 2, 64 * 2, 64 * 2, 10, 10, 1, 1, 64, 64, 5])
    q = divide_clamp(n, d, PAPER)
    # 1/128 px = 0.5 LSB -> rounds up to 1; -0.5 LSB -> magnitude rounds up -> -1.
    assert q.tolist() == [1, -1, 2, 7 << f, -8 << f, 7 << f, -8 << f, 7 << f, -8 << f, 0]
    assert divide_clamp(np.array([5]), np.array([0]), PAPER).tolist() == [0]


def test_divider_matches_exact_rounding_on_random_values():
    rng = np.random.default_rng(7)
    n = rng.integers(-2**33, 2**33, 2000)
    d = rng.integers(1, 2**34, 2000)
    q = divide_clamp(n, d, PAPER)
    exact = np.sign(n) * np.floor(np.abs(n) * 64 / d + 0.5)
    want = np.clip(exact, -512, 448)
    assert (q == want).all()


def tensor(t1, t2, t3, t4, t5, t6, shape=(3, 4)):
    T = np.zeros(shape + (6,), np.int64)
    T[...] = [t1, t2, t3, t4, t5, t6]
    return T


def test_ridge_gate_both_ways():
    # det = t1*t2 - t4^2: 8*4 - 0 = 32 -> not gated; 31 -> gated.
    r = ridge_flow_fixed(tensor(8, 4, 20000, 0, 8, 0), PAPER)
    assert not r.gate.any() and (r.k == 0).all()
    r = ridge_flow_fixed(tensor(31, 1, 20000, 0, 8, 0), PAPER)
    assert r.gate.all() and (r.k > 0).all()


def test_k_is_rss_over_28_and_saturates():
    mul, shift = PAPER.k_scale
    assert (mul, shift) == (73, 19)
    # Row 0 thetaN = (1, 1) -> Un = Vn = 16; tensor with only t3 -> RSS = T3 * 256.
    r = ridge_flow_fixed(tensor(0, 0, 7182, 0, 0, 0, shape=(1, 3)), PAPER)
    assert (r.rss == 7182 * 256).all()
    assert (r.k == (7182 * 256 * 73) >> 19).all()        # = 255: RSS/7168 rounded down
    # Row 0 solves to the clamp (-8, -8); row 1 (det 0, gated) sees thetaN =
    # (-8, -8), so RSS ~ 4 * 32764 * 128^2 and K exceeds k_max.
    T = tensor(8, 8, 0, 0, 32767, 32767, shape=(2, 3))
    T[1] = [32764, 32764, 32764, 32764, 0, 0]
    r = ridge_flow_fixed(T, PAPER)
    assert (r.raw[0] == -8 << PAPER.flow_frac_bits).all()
    assert ((r.rss[1] * 73) >> 19 > PAPER.k_max).all()
    assert (r.k[1] == PAPER.k_max).all()
    assert PAPER.can_clip["k"]


def test_zero_determinant_gives_zero_flow_invalid():
    r = ridge_flow_fixed(tensor(0, 0, 0, 0, 0, 0), PAPER)
    assert not r.valid.any() and (r.raw == 0).all()
    r = ridge_flow_fixed(tensor(4, 4, 10, 4, 3, 3), CONFIGS["algorithm1"])
    assert not r.valid.any() and (r.raw == 0).all()


def test_invalid_pixel_keeps_the_flow_above():
    T = tensor(400, 300, 500, 10, -200, 100, shape=(3, 2))
    T[2, 1] = 0
    r = ridge_flow_fixed(T, PAPER)
    assert r.valid[:2].all() and not r.valid[2, 1]
    assert r.raw[2, 1].tolist() == r.raw[1, 1].tolist()


def test_flat_frames_give_zero_invalid_flow():
    st = FlowModel("paper").flow([const(99, (20, 24))] * 7)
    assert (st.flow == 0).all() and not st.valid.any()
    assert (st.tensor == 0).all()


def test_ridge_solves_a_known_system():
    # t1=t2=800 (real 100), t4 = 0, t5 = -200*8 (real -200) -> u = 2, v = 0.
    r = ridge_flow_fixed(tensor(800, 800, 9000, 0, -1600, 0), PAPER)
    assert (r.raw[..., 0] == 2 << PAPER.flow_frac_bits).all()
    assert (r.raw[..., 1] == 0).all()


def test_velocity_smoothing_exact_sum_then_one_rounding():
    raw = np.zeros((9, 9, 2), np.int64)
    raw[4, 4] = [64, -64]      # 1.0 px at the centre only: weight 2*2/64
    out = velocity_smooth(raw, PAPER, ar())
    # centre: 64*4 = 256 in 2^-12 units -> >> 4 = 16 (2^-8 units) = 1/16 px
    assert out[4, 4].tolist() == [16, -16]
    assert out[4, 5].tolist() == [8, -8]


# -- configurations and whole model -------------------------------------------
def test_unknown_configuration_message():
    with pytest.raises(ValueError, match=r"unknown configuration 'nope' \(known: paper, algorithm1"):
        get_config("nope")


def test_bad_configuration_parameters():
    with pytest.raises(ValueError, match="odd number of taps"):
        FlowConfig(name="x", spatial_taps=(1, 2))
    with pytest.raises(ValueError, match="velocity_taps must sum to"):
        FlowConfig(name="x", velocity_taps=(1, 1, 1))


def test_model_rejects_wrong_frame_count_and_sizes():
    m = FlowModel("paper")
    with pytest.raises(ValueError, match="needs 7 frames per flow field, got 5"):
        m.flow([const(0)] * 5)
    with pytest.raises(ValueError, match="frame 3 is 10x6, expected 9x6"):
        list(m.run([const(0)] * 3 + [const(0, (6, 10))]))


def test_sequence_run_matches_single_windows():
    rng = np.random.default_rng(3)
    base = rng.integers(0, 256, (40, 48)).astype(np.float32)
    import cv2
    base = cv2.GaussianBlur(base, (0, 0), 2)
    frames = [np.clip(np.roll(base, k, axis=1), 0, 255).astype(np.uint8) for k in range(9)]
    m = FlowModel("paper")
    out = list(m.run(frames))
    assert [c for c, _ in out] == [3, 4, 5]
    for c, st in out:
        single = m.flow(frames[c - 3:c + 4])
        assert (single.flow == st.flow).all()


@pytest.mark.parametrize("cfg", ["paper", "algorithm1"])
def test_fixed_and_float_agree_on_smooth_random_frames(cfg):
    import cv2
    rng = np.random.default_rng(5)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (60, 80)), (0, 0), 2.5)
    base = (base - base.min()) / np.ptp(base) * 200 + 20
    c = get_config(cfg)
    frames = []
    for k in range(c.frames_needed):
        M = np.float32([[1, 0, 0.6 * k], [0, 1, -0.3 * k]])
        frames.append(np.clip(cv2.warpAffine(base, M, (80, 60), borderMode=cv2.BORDER_REFLECT), 0, 255).astype(np.uint8))
    fx = FlowModel(cfg).flow(frames)
    fl = FlowModel(cfg, "float").flow(frames)
    # Derivative sets are identical by construction (both round to bytes).
    for a, b in zip(fx.derivatives, fl.derivatives):
        assert (a == b).all()
    inner = fx.valid & fl.valid
    err = np.abs(fx.flow_px - fl.flow_px)[inner]
    assert err.mean() < 0.05 and np.percentile(err, 99) < 0.3
    med = np.median(fx.flow_px[inner], axis=0)
    assert abs(med[0] - 0.6) < 0.1 and abs(med[1] + 0.3) < 0.1
