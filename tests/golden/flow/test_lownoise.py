"""The ``lownoise`` configuration: DER smooths the raw frames over time before its
derivatives, one derivative set straight into OFC.  Its masks and widths by hand, its
derivative set against a hand computation, a deterministic integer model, the float
reference's agreement, proven ranges on extreme input, Yosemite, and ``paper`` /
``improved`` untouched by the new parameter."""

import numpy as np
import pytest

from ridgeflow.golden.flow.arith import IntegerArithmetic, RealArithmetic
from ridgeflow.golden.flow.config import CONFIGS, FlowConfig
from ridgeflow.golden.flow.memory_traffic import memory_port_bytes
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.golden.flow.stages import derivative_set
from ridgeflow.sim.evaluation import evaluate
from ridgeflow.sim.sweep import CANDIDATES, hardware_cost, refit

LOW = CONFIGS["lownoise"]


def test_masks_windows_and_widths():
    assert refit(LOW) == LOW                     # every shift follows from the widths
    assert LOW.frame_smoothing_taps == (1, 2, 2, 2, 1) and LOW.temporal_taps == (1,)
    # gt: (17 -136 0 136 -17) convolved with (1 2 2 2 1), over 9 raw frames
    assert LOW.gt_taps == (17, -102, -238, -102, 0, 102, 238, 102, -17)
    assert LOW.derivative_window == 9 and LOW.derivative_sets == 1
    assert LOW.frames_needed == 9
    iv = LOW.intervals
    # gx on the smoothed frame: 255 x (17 + 136) x 8 / 2^7 = 2,438.4 before the limit
    # of +-1016 (8 x 127, the 5-set temporal sum's range): 11 bits
    assert (iv["derivative_pre"].hi, iv["derivative"].bits) == (2438, 11)
    assert LOW.can_clip["derivative"] and LOW.can_clip["product"]
    for name in ("temporal", "spatial_x", "spatial_y", "tensor_x", "tensor_y"):
        assert not LOW.can_clip[name], name
    # 8 raw frames stored, no derivative set: 8 bytes read, 1 written
    m = memory_port_bytes(LOW)
    assert (m["stored_frames"], m["stored_derivative_sets"], m["bytes_per_pixel"]) == (8, 0, 9)
    assert hardware_cost(LOW)["memory"]["traffic_bits_per_pixel"] == 72
    assert "lownoise" in [n for n, _, _ in CANDIDATES]


def test_paper_and_improved_keep_the_centre_frame():
    for name in ("paper", "algorithm1", "improved"):
        c = CONFIGS[name]
        assert c.frame_smoothing_taps == (1,) and c.gt_taps == c.derivative_taps
        assert c.derivative_window == 5
    assert CONFIGS["paper"].frames_needed == CONFIGS["improved"].frames_needed == 7
    assert CONFIGS["algorithm1"].frames_needed == 5


def test_frame_smoothing_validation():
    with pytest.raises(ValueError, match=r"^frame_smoothing_taps must have an odd number "
                                         r"of taps, not 2$"):
        FlowConfig(name="x", frame_smoothing_taps=(1, 1))
    with pytest.raises(ValueError, match=r"^frame_smoothing_taps must not start or end "
                                         r"with 0, not \(0, 1, 0\)$"):
        FlowConfig(name="x", frame_smoothing_taps=(0, 1, 0))
    with pytest.raises(ValueError, match=r"^frame_smoothing_taps must be integers"):
        FlowConfig(name="x", frame_smoothing_taps=(0.5,))


def test_derivative_set_by_hand():
    # F_k[y, x] = a x + b k + c: gx = round(a x 8 x 204 / 128) (the smoothing's gain 8,
    # the mask's derivative gain 2 x 17 x 2 ... = 204), gt = round(b x 1632 / 128)
    # (sum j gt_j = 204 x 8); rounding half up.
    h, w = 12, 16
    x = np.arange(w)[None, :].repeat(h, 0)
    for a, b, want_x, want_t in ((1, 1, 13, 13), (2, -3, 26, -38), (0, 4, 0, 51)):
        frames = [(a * x + b * k + 60).astype(np.uint8) for k in range(9)]
        d = derivative_set(frames, LOW, IntegerArithmetic(LOW))
        inner = d[:, 2:w - 2]
        assert (inner[..., 0] == want_x).all() and (inner[..., 1] == 0).all()
        assert (inner[..., 2] == want_t).all()
    # the smoothed frame weights the frames 2..6 of the window by 1 2 2 2 1
    frames = [np.zeros((h, w), np.uint8) for _ in range(9)]
    frames[3] = np.tile((np.arange(w) * 4).astype(np.uint8), (h, 1))
    d = derivative_set(frames, LOW, IntegerArithmetic(LOW))
    assert (d[:, 2:w - 2, 0] == (2 * 4 * 204 + 64) >> 7).all()
    with pytest.raises(ValueError, match="derivative set needs 9 frames, got 5"):
        derivative_set(frames[:5], LOW, IntegerArithmetic(LOW))


def _texture_sequence(n, shift=(0.6, -0.3), size=(60, 80), seed=5):
    import cv2
    rng = np.random.default_rng(seed)
    h, w = size
    base = cv2.GaussianBlur(rng.uniform(0, 255, (h, w)), (0, 0), 2.5)
    base = (base - base.min()) / np.ptp(base) * 200 + 20
    frames = []
    for k in range(n):
        M = np.float32([[1, 0, shift[0] * k], [0, 1, shift[1] * k]])
        frames.append(np.clip(cv2.warpAffine(base, M, (w, h), borderMode=cv2.BORDER_REFLECT),
                              0, 255).astype(np.uint8))
    return frames


def test_integer_model_is_deterministic_and_streams_like_single_windows():
    frames = _texture_sequence(11)
    m = FlowModel(LOW)
    a, b = list(m.run(frames)), list(FlowModel("lownoise").run(frames))
    assert [c for c, _ in a] == [4, 5, 6]
    for (ca, sa), (cb, sb) in zip(a, b):
        assert ca == cb and (sa.flow == sb.flow).all() and (sa.valid == sb.valid).all()
        assert sa.flow.dtype.kind == "i"
        single = m.flow(frames[ca - 4:ca + 5])
        assert (single.flow == sa.flow).all() and (single.raw == sa.raw).all()


def test_float_reference_agrees():
    frames = _texture_sequence(LOW.frames_needed)
    fx = FlowModel(LOW).flow(frames)
    fl = FlowModel(LOW, "float").flow(frames)
    # The derivative set is the same integers in both (the float model rounds it
    # half up to the format, as the integer model does): exact.
    for a, b in zip(fx.derivatives, fl.derivatives):
        assert (a == b).all()
    # After it the integer model rounds where the float one does not: within the
    # integer model's rounding (the bound of the paper's test).
    inner = fx.valid & fl.valid
    err = np.abs(fx.flow_px - fl.flow_px)[inner]
    assert err.mean() < 0.05 and np.percentile(err, 99) < 0.3
    med = np.median(fx.flow_px[inner], axis=0)
    assert abs(med[0] - 0.6) < 0.05 and abs(med[1] + 0.3) < 0.05


def test_float_derivative_rounds_like_the_integer_one():
    frames = _texture_sequence(9, seed=11)
    fi = derivative_set(frames, LOW, IntegerArithmetic(LOW))
    ff = derivative_set(frames, LOW, RealArithmetic(LOW))
    assert (fi == ff).all()


def _extreme_sequences(rng, h=37, w=45, n=12):
    yield [rng.choice([0, 255], (h, w)).astype(np.uint8) for _ in range(n)]
    y, x = np.mgrid[:h, :w]
    pats = [((x // 2) % 2) * 255, ((y // 2) % 2) * 255, (((x + y) // 3) % 2) * 255,
            np.zeros((h, w)), np.full((h, w), 255)]
    yield [pats[(k * 3) % len(pats)].astype(np.uint8) for k in range(n)]
    yield [np.full((h, w), 255 if k % 2 else 0, np.uint8) for k in range(n)]


def test_intervals_hold_on_extreme_frames():
    rng = np.random.default_rng(7)
    for frames in _extreme_sequences(rng):
        outs = list(FlowModel(LOW).run(frames))          # raises if a proof is wrong
        assert len(outs) == len(frames) - LOW.frames_needed + 1
        for _, st in outs:
            for name, can in LOW.can_clip.items():
                if not can:
                    assert st.saturation.get(name, 0) == 0, name
            assert LOW.flow_min <= st.flow_px.min() and st.flow_px.max() <= LOW.flow_max


def test_yosemite():
    r = evaluate("yosemite", model="fixed", config="lownoise")
    assert r["aae_deg"] <= 2.40                           # measured 2.368
    assert len(r["frames_used"]) == 9 and r["frames_used"][0] == "yos5.tif"


def test_hardware_builds_its_flow_core_not_its_sensor():
    from ridgeflow.sim.errors import InputError
    from ridgeflow.sim.flow_source import hdl_builds
    from ridgeflow.sim.toolchain.designs import require_hardware
    assert hdl_builds(CONFIGS["paper"]) and hdl_builds(CONFIGS["improved"])
    assert hdl_builds(LOW)
    with pytest.raises(InputError, match=r"^configuration 'lownoise' has no hardware for "
                                         r"--stage sensor: hdl/ builds "):
        require_hardware(LOW, "sensor")
