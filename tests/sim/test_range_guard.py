"""The range guard of the commands: the clamped share in the JSON, and one warning line
on stderr when a flow field has more than CLAMPED_SHARE_LIMIT of its pixels clamped."""

import dataclasses
import json

import cv2
import numpy as np
import pytest

from ridgeflow.golden.io.flo import write_flo
from ridgeflow.golden.io.images import save_grey_png
from ridgeflow.sim.cli.main import main
from ridgeflow.sim.range_guard import CLAMPED_SHARE_LIMIT, RESIZE_ADVICE, RangeGuard


def texture(n, h, w, du, dv=0.0, seed=1, blur=6.0):
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (h + 200, w + 200)), (0, 0), blur)
    base = (base - base.min()) / np.ptp(base) * 230 + 10
    return [np.clip(cv2.warpAffine(base, np.float32([[1, 0, du * k - 100],
                                                      [0, 1, dv * k - 100]]), (w, h)),
                    0, 255).astype(np.uint8) for k in range(n)]


def frame_dir(path, frames):
    path.mkdir()
    for k, f in enumerate(frames):
        save_grey_png(path / f"f{k:03d}.png", f)
    return path


def warnings(err):
    lines = [ln for ln in err.splitlines() if ln.startswith("ridgeflow: warning:")]
    assert len(lines) <= 1, lines
    return lines


def test_guard_threshold_and_report(capsys):
    g = RangeGuard()
    assert g.report() == {"clamped_share": None} and g.message() is None
    assert g.observe(np.zeros((10, 10), bool)) == 0.0
    edge = np.zeros((10, 10), bool)
    edge.flat[:4] = True                                   # exactly the limit: no warning
    assert g.observe(edge) == CLAMPED_SHARE_LIMIT == 0.04
    assert not g.warn() and capsys.readouterr().err == ""
    many = np.zeros((10, 10), bool)
    many.flat[:31] = True
    g.observe(many)
    assert g.report() == {"clamped_share": 0.31} and g.fields_over == 1
    assert g.warn(RESIZE_ADVICE)
    (line,) = warnings(capsys.readouterr().err)
    assert "31.0 %" in line and "1 of 3 flow fields" in line and "-8..7 px/frame" in line
    assert "--resize" in line and "higher frame rate" in line


def test_flow_command_warns_on_fast_motion_only(tmp_path, capsys):
    fast = frame_dir(tmp_path / "fast", texture(8, 20, 40, 11.0))
    slow = frame_dir(tmp_path / "slow", texture(8, 20, 40, 1.5, -0.5))
    assert main(["flow", str(slow), "--out", str(tmp_path / "o1"), "--quiet"]) == 0
    assert warnings(capsys.readouterr().err) == []
    assert main(["flow", str(fast), "--out", str(tmp_path / "o2"), "--quiet"]) == 0
    out, err = capsys.readouterr()
    (line,) = warnings(err)
    assert "of the pixels (more than 4 % in 2 of 2 flow fields)" in line
    assert "scale the frames down" in line and "higher frame rate" in line
    assert out.startswith("wrote 2 flow fields")


def test_eval_json_has_the_clamped_share(tmp_path, capsys):
    fast = frame_dir(tmp_path / "fast", texture(7, 20, 40, 11.0))
    gt = tmp_path / "gt.flo"
    write_flo(gt, np.tile(np.float32([11.0, 0.0]), (20, 40, 1)))
    assert main(["eval", str(fast), "--gt", str(gt), "--at", "f003.png", "--border", "2",
                 "--json"]) == 0
    out, err = capsys.readouterr()
    r = json.loads(out)
    assert r["clamped_share"] > CLAMPED_SHARE_LIMIT and "epe_px" in r
    assert len(warnings(err)) == 1


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    from ridgeflow.golden.obstacle.scene import scene_params, write_scene
    root = tmp_path_factory.mktemp("guard_scenes")
    p = scene_params("straight", frames=8, width=64, height=48, supersample=1)
    write_scene(root / "slow", p)                          # 0.012 m/frame
    write_scene(root / "fast", dataclasses.replace(p, speed=30 * p.speed))
    return root


def test_obstacles_warns_and_reports(scenes, capsys):
    assert main(["obstacles", str(scenes / "slow"), "--json", "--quiet"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["clamped_share"] <= CLAMPED_SHARE_LIMIT
    assert warnings(err) == []
    assert main(["obstacles", str(scenes / "fast"), "--json", "--quiet"]) == 0
    out, err = capsys.readouterr()
    r = json.loads(out)
    assert r["clamped_share"] > CLAMPED_SHARE_LIMIT and "recall" in r
    (line,) = warnings(err)
    assert "--resize WxH" in line
    # the exact flow has no clamp
    assert main(["obstacles", str(scenes / "fast"), "--json", "--quiet", "--flow", "gt"]) == 0
    assert json.loads(capsys.readouterr().out)["clamped_share"] is None
