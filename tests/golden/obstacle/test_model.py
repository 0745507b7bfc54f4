"""Obstacle detection: golden models (float / integer), metrics, command line."""

import json
import shutil

import numpy as np
import pytest

from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.golden.obstacle.model import (Camera, FloatObstacleModel, IntegerObstacleModel,
                             ObstacleParams, majority, obstacle_model, quantise_flow,
                             round_div, temporal_vote)
from ridgeflow.golden.obstacle.metrics import (ObstacleScore, detectable_mask, floor_fp_rate, iou,
                                     motion_at, object_recall, precision, recall,
                                     yaw_error_rad_per_frame)
from ridgeflow.golden.obstacle.scene import camera_info, motion_field, render_image, scene_params, write_scene

SMALL = dict(width=64, height=48, supersample=2)
# 64x48 obstacles are a few pixels tall: a 3x3 majority instead of 5x5.
SMALL_PARAMS = ObstacleParams(spatial_size=3, spatial_width=5, spatial_min=8)


def exact_fields(name, frames=5, border=8, **kw):
    p = scene_params(name, frames=frames, **{**SMALL, **kw})
    h, w = p.height, p.width
    valid = np.zeros((h, w), bool)
    valid[border:h - border, border:w - border] = True
    out = []
    for t in range(frames):
        flow, mask = motion_field(p, t)
        out.append((flow[..., 1], valid, mask))
    return p, Camera.from_dict(camera_info(p)), out


# --------------------------------------------------------------------------
# Arithmetic helpers
# --------------------------------------------------------------------------

def test_round_div_rounds_magnitude_half_up():
    assert [round_div(n, 4) for n in (5, 6, 7, -5, -6, -7, 0)] == [1, 2, 2, -1, -2, -2, 0]
    with pytest.raises(ValueError):
        round_div(1, 0)


def test_majority_and_temporal_vote():
    b = np.zeros((5, 5), bool)
    b[1:4, 1:4] = True
    m = majority(b, 3, 5)
    assert m[2, 2] and m[1, 2] and not m[1, 1] and not m[0, 0]   # corner: 4 of 9
    h = [np.array([1, 0, 1], bool), np.array([1, 1, 0], bool), np.array([0, 0, 1], bool)]
    assert temporal_vote(h, 2).tolist() == [True, False, True]
    assert temporal_vote(h[:1], 2).tolist() == [True, False, True]     # start-up: 1 of 1


@pytest.mark.parametrize("rows, cols, need", [(3, 5, 8), (5, 3, 1), (17, 33, 280), (1, 1, 1)])
def test_majority_matches_a_brute_force_count(rows, cols, need):
    rng = np.random.default_rng(rows * 100 + cols)
    b = rng.random((23, 41)) < 0.55
    pad = np.pad(b, ((rows // 2,), (cols // 2,)))
    count = np.array([[pad[y:y + rows, x:x + cols].sum() for x in range(41)] for y in range(23)])
    assert np.array_equal(majority(b, rows, need, cols), count >= need)
    assert np.array_equal(majority(b, rows, 0, cols), np.ones_like(b))


def test_params_errors():
    with pytest.raises(ValueError, match=r"^spatial_width must be a positive odd integer, not 4$"):
        ObstacleParams(spatial_width=4)
    with pytest.raises(ValueError,
                       match=r"^spatial_min must be in 0..spatial_size\*spatial_width$"):
        ObstacleParams(spatial_size=3, spatial_width=5, spatial_min=16)
    with pytest.raises(ValueError, match=r"^parallax_scale must be 1, 1/2 or 1/4, not 0.3$"):
        ObstacleParams(parallax_scale=0.3)


# --------------------------------------------------------------------------
# Integer vs float
# --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["turn_left", "near_obstacle"])
def test_integer_agrees_with_float_on_exact_flow(name):
    p, cam, fields = exact_fields(name, frames=5)
    fm = FloatObstacleModel(cam, p.width, p.height, SMALL_PARAMS)
    im = IntegerObstacleModel(cam, p.width, p.height, SMALL_PARAMS)
    for v, valid, _ in fields:
        q = quantise_flow(v)            # the same quantised flow for both (the noise is measured)
        a = fm.step(q / 256, valid)
        b = im.step(q, valid)
        # on the exact flow the measured noise is about 0, so a pixel next to the box whose
        # pre-filtered v differs by the integer rounding (1/512 px) may cross the threshold
        assert (a.candidates == b.candidates).mean() >= 0.98
        assert (a.mask == b.mask).mean() >= 0.98
        assert abs(a.yaw_rad_per_frame - b.yaw_rad_per_frame) <= 5e-5
        assert abs(a.speed_m_per_frame - b.speed_m_per_frame) <= 0.01 * p.speed
        t = a.rows["trusted"] & b.rows["trusted"]
        assert t.sum() >= 0.5 * p.height
        d_off = np.abs(b.rows["offset"][t] / 256 - a.rows["offset"][t])
        # rows whose inlier sets differ by a pixel or two (next to the box) may differ more
        assert np.mean(d_off <= 2 / 256) >= 0.9 and d_off.max() <= 0.05
        assert np.abs(b.rows["slope"][t] / 2**20 - a.rows["slope"][t]).max() <= 2e-4


def test_integer_agrees_with_float_on_flow_core_output():
    p = scene_params("turn_right", frames=8, **SMALL)
    frames = [render_image(p, t) for t in range(p.frames)]
    cam = Camera.from_dict(camera_info(p))
    fm = FloatObstacleModel(cam, p.width, p.height, SMALL_PARAMS)
    im = IntegerObstacleModel(cam, p.width, p.height, SMALL_PARAMS)
    n = 0
    for _, st in FlowModel("paper", "fixed").run(frames):
        a = fm.step(st.flow_px[..., 1], st.valid)
        b = im.step(st.flow[..., 1], st.valid)
        assert (a.mask == b.mask).mean() >= 0.98
        # the noise is measured on each model's own residual: at 64x48 the rows near the
        # trust limit may fall either way, and each moves the yaw by a few 1e-4 (both
        # are about 1.5e-3 from the truth here)
        assert abs(a.yaw_rad_per_frame - b.yaw_rad_per_frame) <= 5e-4
        n += 1
    assert n == 2


def test_candidates_at_the_design_ratio_are_the_candidates():
    p = scene_params("near_obstacle", frames=8, **SMALL)
    frames = [render_image(p, t) for t in range(p.frames)]
    cam = Camera.from_dict(camera_info(p))
    for model in (IntegerObstacleModel, FloatObstacleModel):
        det = model(cam, p.width, p.height, SMALL_PARAMS)
        n = 0
        for _, st in FlowModel("paper", "fixed").run(frames):
            fr = det.step(st.flow[..., 1] if model is IntegerObstacleModel else st.flow_px[..., 1],
                          st.valid)
            assert np.array_equal(fr.candidates_at(0.5, st.valid), fr.candidates)
            low, high = fr.candidates_at(0.2, st.valid), fr.candidates_at(1.0, st.valid)
            assert (high <= fr.candidates).all() and (fr.candidates <= low).all()
            assert low.sum() > fr.candidates.sum() > high.sum()
            n += 1
        assert n == 2
    with pytest.raises(ValueError, match="^ratio must be a positive number, not 0$"):
        fr.candidates_at(0, st.valid)
    with pytest.raises(ValueError, match="^valid is "):
        fr.candidates_at(0.5, st.valid[1:])


def test_integer_model_rejects_float_input():
    cam = Camera(50.0, 31.5, 23.5, 0.45, 12.0)
    with pytest.raises(ValueError):
        IntegerObstacleModel(cam, 64, 48).step(np.zeros((48, 64)), np.ones((48, 64), bool))
    with pytest.raises(ValueError):
        FloatObstacleModel(cam, 64, 48).step(np.zeros((40, 64)), np.ones((40, 64), bool))
    with pytest.raises(ValueError):
        obstacle_model("hdl", cam, 64, 48)


# --------------------------------------------------------------------------
# Ground-plane estimates
# --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["turn_left", "turn_right", "no_obstacle"])
@pytest.mark.parametrize("kind", ["float", "fixed"])
def test_ground_plane_fit_recovers_yaw_and_speed(name, kind):
    p, cam, fields = exact_fields(name, frames=2, width=160, height=120)
    m = obstacle_model(kind, cam, p.width, p.height)
    for v, valid, _ in fields:
        fr = m.step(quantise_flow(v) if kind == "fixed" else v, valid)
    assert fr.yaw_rad_per_frame == pytest.approx(p.yaw, abs=0.03 * abs(p.yaw) + 3e-5)
    assert fr.speed_m_per_frame == pytest.approx(p.speed, rel=0.02)


def test_exact_flow_detects_near_obstacle():
    p, cam, fields = exact_fields("near_obstacle", frames=3, width=160, height=120)
    m = FloatObstacleModel(cam, p.width, p.height)
    for v, valid, gt in fields:
        fr = m.step(v, valid)
        assert fr.mask.sum() > 200
        assert precision(fr.mask, gt, valid) > 0.95
        # positive residual on the obstacle, none on the floor far from it
        assert fr.mask[gt].mean() > 0.2


# --------------------------------------------------------------------------
# Causality
# --------------------------------------------------------------------------

def test_integer_rows_do_not_depend_on_rows_below():
    # the pre-filter's window reaches R rows below (the hardware delays the rows by R)
    R = len(SMALL_PARAMS.prefilter_taps) // 2
    assert R == 3
    p, cam, fields = exact_fields("turn_left", frames=2)
    rng = np.random.default_rng(1)
    for j in (20, 30, 40):
        a_model = IntegerObstacleModel(cam, p.width, p.height, SMALL_PARAMS)
        b_model = IntegerObstacleModel(cam, p.width, p.height, SMALL_PARAMS)
        for k, (v, valid, _) in enumerate(fields):
            va = quantise_flow(v)
            vb = va.copy()
            if k == len(fields) - 1:          # the previous frame is the same for both
                vb[j + 1 + R:] += rng.integers(-600, 600, vb[j + 1 + R:].shape)
            a, b = a_model.step(va, valid), b_model.step(vb, valid)
        assert not np.array_equal(a.residual[j + 1:], b.residual[j + 1:])
        assert np.array_equal(a.residual[:j + 1], b.residual[:j + 1])
        assert np.array_equal(a.candidates[:j + 1], b.candidates[:j + 1])
        for key, val in a.rows.items():
            assert np.array_equal(val[:j + 1], b.rows[key][:j + 1]), key
        r = SMALL_PARAMS.spatial_size // 2
        assert np.array_equal(a.mask[:j + 1 - r], b.mask[:j + 1 - r])


def test_integer_widths_at_320x240():
    cam = Camera.from_dict(camera_info(scene_params("straight")))
    wd = IntegerObstacleModel(cam, 320, 240).widths()
    assert wd["n"] == 9 and wd["SXV"] <= 30 and wd["speed_den"] <= 64


# --------------------------------------------------------------------------
# Metrics on hand-made masks
# --------------------------------------------------------------------------

def test_pixel_metrics_on_hand_made_masks():
    gt = np.zeros((4, 5), bool)
    gt[1:3, 1:3] = True                       # 4 obstacle pixels
    pred = np.zeros((4, 5), bool)
    pred[1, 1:4] = True                       # 2 TP, 1 FP
    valid = np.ones((4, 5), bool)
    assert precision(pred, gt, valid) == pytest.approx(2 / 3)
    assert recall(pred, gt, valid) == pytest.approx(2 / 4)
    assert iou(pred, gt, valid) == pytest.approx(2 / 5)
    floor = ~gt
    assert floor_fp_rate(pred, floor, valid) == pytest.approx(1 / 16)
    valid[1, 3] = False                       # the FP is not scored
    assert precision(pred, gt, valid) == 1.0
    assert floor_fp_rate(pred, floor, valid) == 0.0
    assert precision(np.zeros_like(gt), gt) is None          # nothing detected: no value
    assert yaw_error_rad_per_frame([0.001, None], [0.002, 0.001]) == pytest.approx(0.001)


def test_object_recall_on_hand_made_masks():
    inst = np.zeros((30, 40), np.int32)
    inst[2:14, 2:14] = 1                      # 144 px
    inst[15:25, 20:30] = 2                    # 100 px
    inst[27:29, 2:4] = 3                      # 4 px: below 50 detectable pixels, not counted
    pred = np.zeros((30, 40), bool)
    pred[2:7, 2:14] = True                    # 42 % of instance 1
    pred[15:20, 20:25] = True                 # 25 % of instance 2
    assert object_recall(pred, inst) == pytest.approx(0.5)
    det = inst > 0
    det[20:25, 20:30] = False                 # instance 2: 50 detectable px, 25 detected
    assert object_recall(pred, inst, det) == pytest.approx(1.0)
    det[15:25, 25:30] = False                 # 25 detectable px left: not counted
    assert object_recall(pred, inst, det) == pytest.approx(1.0)
    det[7:14, 2:14] = False                   # instance 1: 60 detectable px, all detected
    det[2:7, 2:14] = False
    det[2:7, 2:13] = True                     # 55 px, all detected
    assert object_recall(pred, inst, det) == pytest.approx(1.0)
    assert object_recall(pred & False, inst, det) == 0.0
    assert object_recall(np.zeros_like(pred), np.zeros_like(inst)) is None


def test_score_totals_and_scene_without_obstacles():
    sc = ObstacleScore()
    gt = np.zeros((20, 20), bool)
    gt[5:15, 5:15] = True
    pred = gt.copy()
    pred[0, :] = True                         # 20 floor false positives
    valid = np.ones((20, 20), bool)
    sc.add(pred, gt, valid, ~gt, yaw_estimate=0.002, yaw_true=0.001)
    empty = np.zeros((20, 20), bool)
    sc.add(empty, empty, valid, ~empty, yaw_estimate=None, yaw_true=0.0)
    r = sc.result()
    assert r["precision"] == pytest.approx(100 / 120)
    assert r["recall"] == 1.0 and r["iou"] == pytest.approx(100 / 120)
    assert r["object_recall"] == 1.0 and r["instances"] == 1
    assert r["floor_fp_rate"] == pytest.approx(20 / (300 + 400))
    assert r["yaw_error_rad_per_frame"] == pytest.approx(0.0005)
    assert r["frames_scored"] == 2


def test_detectable_is_where_exact_flow_leaves_the_ground_plane():
    p, cam, fields = exact_fields("near_obstacle", frames=1, width=160, height=120)
    v, valid, gt = fields[0]
    speed, yaw = motion_at(camera_info(p), 0)
    det = detectable_mask(v, cam, speed, yaw)
    assert not det[~gt & valid].any()         # the floor and the sky are never detectable
    assert 0.2 < det[gt].mean() < 0.9         # the upper part of the box is
    assert motion_at({"speed_m_per_frame": [1.0, 3.0], "yaw_rad_per_frame": 0.5}, 1) == (2.0, 0.5)


# --------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("scenes")
    write_scene(root / "near", scene_params("near_obstacle", frames=8, width=64, height=48,
                                            supersample=1))
    return root


@pytest.fixture
def cli():
    from ridgeflow.sim.cli import main as cli_module
    added = "ridgeflow.sim.cli.cmd_obstacles" not in cli_module.COMMAND_MODULES
    if added:
        cli_module.COMMAND_MODULES.append("ridgeflow.sim.cli.cmd_obstacles")
    yield cli_module.main
    if added:
        cli_module.COMMAND_MODULES.remove("ridgeflow.sim.cli.cmd_obstacles")


def _fail(capsys, main, *argv):
    assert main(list(argv)) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ridgeflow: error: ") and "\n" not in err
    return err


def test_cli_writes_masks_and_overlays(cli, scene_dir, tmp_path, capsys):
    from ridgeflow.golden.io.images import load_grey, list_frames
    out = tmp_path / "out"
    assert cli(["obstacles", str(scene_dir / "near"), "--out", str(out), "--quiet"]) == 0
    masks = sorted(p.name for p in list_frames(out / "masks"))
    assert masks == ["frame0003.png", "frame0004.png"]      # 8 frames, 7 per flow field
    assert sorted(p.name for p in list_frames(out / "overlays")) == masks
    m = load_grey(out / "masks" / "frame0003.png")
    assert m.shape == (48, 64) and set(np.unique(m)) <= {0, 255}
    capsys.readouterr()
    # a directory of scenes: outputs under OUTDIR/<scene>/, exact flow: every frame
    out2 = tmp_path / "out2"
    assert cli(["obstacles", str(scene_dir), "--flow", "gt", "--model", "float",
                "--out", str(out2), "--json", "--quiet"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert len(list_frames(out2 / "near" / "masks")) == 8
    for k in ("precision", "recall", "iou", "object_recall", "floor_fp_rate",
              "yaw_error_rad_per_frame", "frames", "scenes", "model"):
        assert k in r
    assert r["frames"] == 8 and r["scenes"] == ["near"] and r["model"] == "float"
    assert r["per_scene"]["near"]["frames_scored"] == 8


def test_cli_json_scores_fixed(cli, scene_dir, capsys):
    assert cli(["obstacles", str(scene_dir / "near"), "--json", "--model", "fixed",
                "--flow", "gt", "--quiet"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["frames"] == 8 and r["obstacle_model"] == "fixed"
    assert 0.0 <= r["floor_fp_rate"] <= 0.01
    assert r["yaw_error_rad_per_frame"] < 1e-3


@pytest.mark.skipif(not all(shutil.which(t) for t in ("verilator", "g++", "make")),
                    reason="verilator, g++ or make missing")
def test_cli_hdl_detection_equals_the_integer_model(cli, scene_dir, tmp_path, capsys):
    """--model hdl: the obstacle pipeline simulated in Verilator (checked against the
    integer model inside), so its masks and scores are the fixed model's."""
    from ridgeflow.golden.io.images import list_frames, load_grey
    outs = {}
    for model in ("fixed", "hdl"):
        out = tmp_path / model
        assert cli(["obstacles", str(scene_dir / "near"), "--flow", "gt", "--model", model,
                    "--backend", "verilator", "--out", str(out), "--json", "--quiet"]) == 0
        outs[model] = (json.loads(capsys.readouterr().out), out)
    (rf, of), (rh, oh) = outs["fixed"], outs["hdl"]
    assert rh["obstacle_model"] == "hdl" and rh["hardware"]["mismatches"] == 0
    assert rh["hardware"]["frames"] == 8
    for k in ("precision", "recall", "object_recall", "floor_fp_rate",
              "yaw_error_rad_per_frame"):
        assert rh[k] == rf[k], k
    names = [p.name for p in list_frames(of / "masks")]
    assert names and names == [p.name for p in list_frames(oh / "masks")]
    for n in names:
        assert (load_grey(of / "masks" / n) == load_grey(oh / "masks" / n)).all(), n


def test_cli_errors(cli, scene_dir, tmp_path, capsys):
    near = scene_dir / "near"
    assert "--out" in _fail(capsys, cli, "obstacles", str(near))
    assert "no such scene" in _fail(capsys, cli, "obstacles", str(tmp_path / "nope"), "--json")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "no frames" in _fail(capsys, cli, "obstacles", str(empty), "--json")
    # missing camera.json
    bare = tmp_path / "bare"
    shutil.copytree(near, bare, ignore=shutil.ignore_patterns("camera.json"))
    assert "camera" in _fail(capsys, cli, "obstacles", str(bare), "--json", "--flow", "gt")
    # camera.json for another image size
    cam = json.loads((near / "camera.json").read_text())
    cam["width"] = 320
    bad_cam = tmp_path / "cam320.json"
    bad_cam.write_text(json.dumps(cam))
    assert "64x48" in _fail(capsys, cli, "obstacles", str(near), "--camera", str(bad_cam),
                            "--json")
    # camera.json without the required keys / not JSON
    (tmp_path / "nokeys.json").write_text("{}")
    assert "focal_px" in _fail(capsys, cli, "obstacles", str(near), "--camera",
                               str(tmp_path / "nokeys.json"), "--json")
    (tmp_path / "junk.json").write_text("{")
    _fail(capsys, cli, "obstacles", str(near), "--camera", str(tmp_path / "junk.json"), "--json")
    # ground-truth masks of the wrong size, or missing
    masks = tmp_path / "masks"
    masks.mkdir()
    from ridgeflow.golden.io.images import save_grey_png
    for t in range(8):
        save_grey_png(masks / f"frame{t:04d}.png", np.zeros((10, 10), np.uint8))
    # (errors found mid-run: --quiet, or the cleared progress bar precedes the line)
    assert "10x10" in _fail(capsys, cli, "obstacles", str(near), "--json", "--flow", "gt",
                            "--gt-masks", str(masks), "--quiet")
    assert "masks" in _fail(capsys, cli, "obstacles", str(near), "--json", "--gt-masks",
                            str(tmp_path / "none"), "--quiet")
    # --flow gt without the exact flow
    noflow = tmp_path / "noflow"
    shutil.copytree(near, noflow, ignore=shutil.ignore_patterns("flow"))
    assert "exact flow" in _fail(capsys, cli, "obstacles", str(noflow), "--json",
                                 "--flow", "gt", "--quiet")
    # too few frames for the flow core
    short = tmp_path / "short"
    shutil.copytree(near, short)
    for t in range(4, 8):
        (short / f"frame{t:04d}.png").unlink()
    assert "frames" in _fail(capsys, cli, "obstacles", str(short), "--json", "--quiet")
