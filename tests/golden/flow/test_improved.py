"""The ``improved`` configuration: a smaller angular error than OpenCV's Farneback on
Yosemite (measured side by side) with paper's 7 frames and 2 stored derivative sets,
proven ranges that hold on extreme input, the translating tree, and ``paper`` /
``algorithm1`` untouched."""

import argparse
import json

import numpy as np
import pytest

from ridgeflow.golden.flow.config import CONFIGS, FlowConfig
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.sim.opencv_bench import farneback_flow, hardware_fps
from ridgeflow.sim.evaluation import evaluate
from ridgeflow.sim.sweep import CANDIDATES, hardware_cost, refit, tree_stats
from ridgeflow.sim.sequences import load_frames

IMPROVED = CONFIGS["improved"]


@pytest.fixture(scope="module")
def farneback_yosemite():
    """Farneback (fixed parameters) on yos9 -> yos10, scored like ours."""
    from ridgeflow.golden.io.flo import read_flo
    from ridgeflow.golden.flow.metrics import score, yosemite_mask
    from ridgeflow.sim.sequences import BUNDLED
    frames, names = load_frames("yosemite")
    i = names.index("yos9.tif")
    gt = read_flo(BUNDLED["yosemite"]["gt"])
    return score(farneback_flow(frames[i], frames[i + 1]), gt, mask=yosemite_mask(gt),
                 border=8)


@pytest.mark.parametrize("model", ["fixed", "float"])
def test_improved_beats_farneback_on_yosemite(farneback_yosemite, model):
    ours = evaluate("yosemite", model=model, config="improved")
    fb = farneback_yosemite
    assert ours["pixels"] == fb["pixels"] == 53467
    # Below: at least 1 % less angular error (measured: integer 2.770 against 2.859 deg,
    # 3.1 % less; float 2.809, 1.7 % less).  The 5-set temporal mask [1 2 2 2 1]
    # (improved_t5) gave 16 % less, but needs 4 stored derivative sets.
    assert ours["aae_deg"] < 0.99 * fb["aae_deg"], (ours["aae_deg"], fb["aae_deg"])
    # End-point error, dominated by the largest motions (4-5 px/frame, lower left),
    # where a single-scale method is weakest: with 3 derivative sets it is above
    # Farneback's (measured 0.166 and 0.171 against 0.139 px, 19-23 % more); a bound
    # against regressions, not a claim to beat it.
    assert ours["epe_px"] < 1.3 * fb["epe_px"], (ours["epe_px"], fb["epe_px"])
    # 7 frames centred on yos9, as paper's.
    assert ours["frames_used"][0] == "yos6.tif" and ours["frames_used"][-1] == "yos12.tif"


def test_improved_is_what_the_sweep_rule_derives():
    # Every shift follows from the stated widths (refit), so the record is reproducible.
    assert refit(IMPROVED) == IMPROVED
    # Temporal mask [1 1 1]: 3 derivative sets (2 of them stored), and with the 5-tap
    # derivative 3 + 4 = 7 input frames, as paper.
    assert IMPROVED.temporal_taps == (1, 1, 1)
    assert IMPROVED.frames_needed == 7 and IMPROVED.derivative_sets == 3
    assert IMPROVED.frames_needed == CONFIGS["paper"].frames_needed
    names = [n for n, _, _ in CANDIDATES]
    assert "improved" in names and "improved_t111" not in names


def test_temporal_variants_of_improved_in_the_sweep():
    cands = {n: c for n, c, _ in CANDIDATES}
    masks = {n: cands[n].temporal_taps for n in ("improved_t3", "improved_t5", "improved_t343")}
    assert masks == {"improved_t3": (1, 2, 1), "improved_t5": (1, 2, 2, 2, 1),
                     "improved_t343": (3, 4, 3)}
    for name in masks:                                    # one change from improved each
        assert cands[name] != IMPROVED and cands[name].with_(
            name="improved", temporal_taps=(1, 1, 1), temporal_bits=10, spatial_shift_x=0,
            product_shift=16) == IMPROVED, name
    # The 5-set mask is the previous improved: sum +-8 x 127 = +-1016 in 11 bits, x pass
    # 18 x 1016 = 18,288 shifted by 2 into 14 bits, products /2^15; 9 frames, and
    # 4 stored derivative sets: 160 bits of traffic per pixel instead of 112.
    t5 = cands["improved_t5"]
    assert (t5.temporal_bits, t5.spatial_shift_x, t5.spatial_shift_y, t5.product_shift) == \
        (11, 2, 0, 15)
    assert t5.frames_needed == 9 and t5.derivative_sets == 5
    mem = hardware_cost(t5)["memory"]
    assert mem["stored_derivative_sets"] == 4 and mem["traffic_bits_per_pixel"] == 160


def test_improved_widths_and_which_saturators_can_clip():
    iv = IMPROVED.intervals
    assert iv["derivative"].bits == 8                     # derivative set: 3 signed bytes
    # Temporal sum of 3 derivatives of +-127: +-381, 10 bits signed (exact).
    assert (iv["temporal_pre"].lo, iv["temporal_pre"].hi) == (-381, 381)
    assert iv["temporal_pre"].bits == IMPROVED.temporal_bits == 10
    # Spatial mask sum 18: x pass unshifted 18 x 381 = 6,858 (14 bits), y pass
    # unshifted 18 x 6,858 = 123,444 (18 bits): neither saturator can clip.
    assert iv["spatial_x_pre"].hi == 6858 and iv["spatial_x_pre"].bits == 14
    assert iv["spatial_y_pre"].hi == 123444 and iv["spatial_y_pre"].bits == 18
    # Products: 123,444^2 / 2^16 = 232,520 needs 19 bits, saturated to 18 (one bit of
    # headroom, the refit rule, as in paper).
    assert iv["product_sq_pre"].hi == 232520 and iv["product_sq_pre"].bits == 19
    assert iv["spatial"].bits <= 18                       # tensor-product multiplier operands
    assert iv["tensor_sq"].bits <= 18 and iv["tensor_cross"].bits <= 18
    assert iv["a"].bits <= 18                             # ridge off, k_max 0: A = T
    assert iv["output"].fits(16)
    clip = IMPROVED.can_clip
    assert clip["derivative"] and clip["product"]
    for name in ("temporal", "spatial_x", "spatial_y", "tensor_x", "tensor_y"):
        assert not clip[name], name


def _extreme_sequences(rng, h=37, w=45, n=12):
    yield [rng.choice([0, 255], (h, w)).astype(np.uint8) for _ in range(n)]
    yield [rng.integers(0, 256, (h, w), dtype=np.uint8) for _ in range(n)]
    # Full-contrast stripes and checkerboards alternating in time: every
    # derivative at its limit, products and sums at their extremes.
    y, x = np.mgrid[:h, :w]
    pats = [((x // 2) % 2) * 255, ((y // 2) % 2) * 255, (((x + y) // 3) % 2) * 255,
            np.zeros((h, w)), np.full((h, w), 255)]
    yield [pats[(k * 3) % len(pats)].astype(np.uint8) for k in range(n)]
    yield [np.full((h, w), 255 if k % 2 else 0, np.uint8) for k in range(n)]


def test_improved_intervals_hold_on_extreme_frames():
    rng = np.random.default_rng(7)
    for frames in _extreme_sequences(rng):
        for model in ("fixed", "float"):
            outs = list(FlowModel(IMPROVED, model).run(frames))  # raises if a proof is wrong
            assert len(outs) == len(frames) - IMPROVED.frames_needed + 1
            for _, st in outs:
                for name, can in IMPROVED.can_clip.items():
                    if model == "fixed" and not can:
                        assert st.saturation.get(name, 0) == 0, name
                f = st.flow_px
                assert np.isfinite(f).all()
                assert f.min() >= IMPROVED.flow_min and f.max() <= IMPROVED.flow_max


def test_improved_translating_tree(farneback_yosemite):
    frames, _ = load_frames("translating_tree")
    fb = farneback_flow(frames[20], frames[21])[20:-20, 20:-20]
    known_median = float(np.median(fb[..., 0]))          # ~1.99 px/frame
    assert 1.73 <= known_median <= 2.26                   # the sequence's documented range
    t = tree_stats(IMPROVED, "fixed", frame=20, margin=20)
    assert abs(t["u_median"] - known_median) < 0.1, (t, known_median)
    assert abs(t["u_mean"] - known_median) < 0.1
    assert abs(t["v_mean"]) < 0.05 and abs(t["v_median"]) < 0.05
    assert t["u_std"] < 0.2 and t["v_std"] < 0.1


def test_paper_and_algorithm1_unchanged():
    assert CONFIGS["paper"] == FlowConfig(name="paper")
    assert CONFIGS["algorithm1"] == FlowConfig(name="algorithm1", temporal_taps=(0, 4, 0),
                                               ridge=False)
    r = evaluate("yosemite", model="fixed", config="paper")
    assert 6.3 <= r["aae_deg"] <= 6.4


def test_hardware_cost_of_paper_and_improved():
    p, q = hardware_cost(CONFIGS["paper"]), hardware_cost(IMPROVED)
    rows = {lb["pass"]: (lb["rows"], lb["bits_per_pixel"]) for lb in p["line_buffers"]}
    assert rows == {"derivative_y": (4, 16), "spatial_y": (4, 33), "tensor_y": (2, 90),
                    "ridge_feedback": (1, 20), "velocity_y": (6, 27)}
    rows = {lb["pass"]: (lb["rows"], lb["bits_per_pixel"]) for lb in q["line_buffers"]}
    assert rows == {"derivative_y": (4, 16), "spatial_y": (6, 42), "tensor_y": (10, 108),
                    "ridge_feedback": (1, 20), "velocity_y": (10, 31)}
    assert p["memory"]["traffic_bits_per_pixel"] == 112
    # 4 stored frames (32 bits read, 8 written) and 2 stored derivative sets of 24 bits
    # (48 read, 24 written): 112 bits per pixel and 80 bits of storage, as paper.
    assert q["memory"]["traffic_bits_per_pixel"] == 112
    assert q["memory"]["stored_frames"] == 4 and q["memory"]["stored_derivative_sets"] == 2
    assert q["memory"]["capacity_bits_per_pixel"] == p["memory"]["capacity_bits_per_pixel"] == 80
    assert q["memory"]["derivative_set_bits"] == 24
    assert all(not m["over_18_bits"] for m in q["multipliers"])
    assert q["multiplier_count"] == 13 and q["fits_fx60"]
    # Constant multiplies (shift-and-add logic): paper 6 + 24 + 36 (+-8 in the derivative,
    # 3 in the spatial and 5 in the tensor masks, times channels and passes); improved
    # only the derivative's x17 and x136 (powers of two elsewhere).
    assert p["constant_multiplies"] == {"derivative": 6, "temporal": 0, "spatial": 24,
                                        "tensor": 36, "velocity": 0}
    assert q["constant_multiplies"] == {"derivative": 12, "temporal": 0, "spatial": 0,
                                        "tensor": 0, "velocity": 0}
    # DSP48 of the variable multipliers: paper 22 multipliers, one over 18 bits (23
    # blocks; `ridgeflow synth --stage sensor` gives its OFC 21), improved 13.
    assert (p["dsp48"], q["dsp48"]) == (23, 13)
    assert q["vblank_lines"] <= 10 and q["flush_rows"] == 15


def test_hardware_frame_rate_formula():
    assert hardware_fps(640, 480) == pytest.approx(100e6 / (640 * 490))
    assert hardware_fps(316, 252) == pytest.approx(100e6 / (316 * 262))


def test_sweep_and_bench_register_their_subcommands():
    from ridgeflow.sim.cli import cmd_bench_opencv
    from ridgeflow.sim.cli import cmd_sweep
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    cmd_sweep.add_parser(sub)
    cmd_bench_opencv.add_parser(sub)
    a = parser.parse_args(["sweep", "--only", "improved", "--json"])
    assert a.func is cmd_sweep.run_sweep and a.json
    b = parser.parse_args(["bench-opencv", "--json"])
    assert b.func is cmd_bench_opencv.run_bench_opencv


def test_sweep_json_for_one_candidate(capsys):
    from ridgeflow.sim.cli import cmd_sweep
    parser = argparse.ArgumentParser()
    cmd_sweep.add_parser(parser.add_subparsers())
    args = parser.parse_args(["sweep", "--only", "improved", "--json"])
    args.func(args)
    out = json.loads(capsys.readouterr().out)
    (row,) = out["candidates"]
    assert row["name"] == "improved"
    assert set(row["yosemite"]) == {"fixed", "float"}
    assert row["yosemite"]["fixed"]["aae_deg"] < 2.8          # measured 2.770
    assert {"u_mean", "u_std", "v_mean", "v_std"} <= set(row["tree"]["fixed"])


def test_improved_ridge_hardware_matches_golden():
    """ridgeflow.hdl.flow.ridge.RidgeFlow elaborated from ``improved`` (no ridge, k_max 0, 18-bit
    tensors) against ridgeflow.golden.flow.ridge.ridge_flow_fixed, bit for bit, with stalls."""
    from ridgeflow.golden.flow.ridge import ridge_flow_fixed
    from ridgeflow.hdl.flow.ridge import RidgeFlow, min_width
    from ridgeflow.sim.harness.pysim_stream import frames_to_payloads, payloads_to_frames, run_stream

    narrowest = min_width(IMPROVED)
    rng = np.random.default_rng(11)
    hi = (1 << (IMPROVED.tensor_bits_y - 1)) - 1
    frames = []
    for h, w in ((4, narrowest + 1), (3, narrowest)):   # two sizes, the narrowest one
        t = 0
        for _ in range(3):                                  # rank 3: a real tensor
            g = rng.integers(-200, 200, (h, w, 3))
            t = t + np.stack([g[..., a] * g[..., b] for a, b in
                              ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))], -1)
        t[rng.random((h, w)) < 0.2] = 0                     # flat: det 0, flow from above
        small = rng.random((h, w)) < 0.3
        t[small] //= 3000                                   # weak texture
        frames.append(np.clip(t, -hi - 1, hi))
    dut = RidgeFlow(IMPROVED, max_width=narrowest + 1, max_height=4)
    payloads, side = frames_to_payloads([f.tolist() for f in frames],
                                        width=dut.width, height=dut.height)
    got = payloads_to_frames(run_stream(dut, payloads, len(payloads), 0.3, 0.3, 2,
                                        sideband=side))
    want = []
    for T in frames:
        r = ridge_flow_fixed(T, IMPROVED)
        want.append([[{"u": int(r.raw[y, x, 0]), "v": int(r.raw[y, x, 1]),
                       "valid": int(r.valid[y, x])} for x in range(T.shape[1])]
                     for y in range(T.shape[0])])
        assert (~r.valid).any() and r.valid.any()
    assert got == want
