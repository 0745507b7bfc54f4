"""ridgeflow obstacles on footage: plain frame directories and videos with --camera FILE."""

import csv
import json

import cv2
import numpy as np
import pytest

from ridgeflow.golden.io.images import list_frames, load_grey
from ridgeflow.golden.obstacle.scene import camera_info, render_image, scene_params
from ridgeflow.sim.cli import main as cli_module

W, H, N = 64, 48, 9


@pytest.fixture(scope="module")
def footage(tmp_path_factory):
    """Frames of a ready-made scene under camera-like names, and its camera file."""
    root = tmp_path_factory.mktemp("footage")
    p = scene_params("near_obstacle", frames=N, width=W, height=H, supersample=1)
    frames = root / "frames"
    frames.mkdir()
    for t in range(N):
        cv2.imwrite(str(frames / f"img_{t + 10}.png"), render_image(p, t))
    info = camera_info(p)
    cam = {k: info[k] for k in ("focal_px", "cx", "cy", "height_m", "pitch_deg")}
    (root / "camera.json").write_text(json.dumps(cam))
    return root, cam


def run(*argv):
    return cli_module.main(["obstacles", *map(str, argv)])


def fail(capsys, *argv):
    assert run(*argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ridgeflow: error: ") and "\n" not in err, err
    return err.removeprefix("ridgeflow: error: ")


def test_frame_directory_writes_masks_overlays_animation_and_ego_motion(footage, tmp_path,
                                                                         capsys):
    root, _ = footage
    out = tmp_path / "out"
    assert run(root / "frames", "--camera", root / "camera.json", "--out", out, "--quiet") == 0
    assert "ego-motion" in capsys.readouterr().out
    names = [p.name for p in list_frames(out / "masks")]
    assert names == [f"img_{t}.png" for t in range(13, 16)]      # 9 frames, 7 per flow field
    assert [p.name for p in list_frames(out / "overlays")] == names
    m = load_grey(out / "masks" / names[0])
    assert m.shape == (H, W) and set(np.unique(m)) <= {0, 255}
    ok, anim = cv2.imreadanimation(str(out / "overlay.gif"))
    assert ok and len(anim.frames) == 3 and anim.frames[0].shape[:2] == (H, W)
    rows = list(csv.DictReader(open(out / "ego_motion.csv")))
    assert [r["frame"] for r in rows] == [n.removesuffix(".png") for n in names]
    assert all(r["yaw_rad_per_frame"] and r["speed_m_per_frame"] for r in rows)
    assert abs(float(rows[-1]["speed_m_per_frame"]) - 0.012) < 0.006     # the scene's speed


def test_video_with_camera_and_resize(footage, tmp_path):
    root, cam = footage
    video = tmp_path / "drive.avi"
    wr = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (2 * W, 2 * H))
    assert wr.isOpened()
    for p in list_frames(root / "frames"):
        wr.write(cv2.cvtColor(cv2.resize(load_grey(p), (2 * W, 2 * H)), cv2.COLOR_GRAY2BGR))
    wr.release()
    big = dict(cam, focal_px=2 * cam["focal_px"], cx=2 * cam["cx"] + 0.5,
               cy=2 * cam["cy"] + 0.5, width=2 * W, height=2 * H)
    (tmp_path / "cam2.json").write_text(json.dumps(big))
    out = tmp_path / "out"
    assert run(video, "--camera", tmp_path / "cam2.json", "--resize", f"{W}x{H}",
               "--out", out, "--quiet", "--max-frames", 8) == 0
    assert [p.name for p in list_frames(out / "masks")] == ["drive_00003.png", "drive_00004.png"]
    assert load_grey(out / "masks" / "drive_00003.png").shape == (H, W)
    assert (out / "overlay.gif").is_file() and (out / "ego_motion.csv").is_file()


def test_animation_falls_back_to_mp4(monkeypatch, tmp_path):
    from ridgeflow.sim import obstacles
    monkeypatch.delattr(cv2, "imwriteanimation")
    frames = [np.full((H, W, 3), 40 * k, np.uint8) for k in range(4)]
    path = obstacles.write_animation(tmp_path, frames)
    assert path.name == "overlay.mp4" and path.stat().st_size > 0
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened() and cap.read()[0]
    cap.release()


@pytest.mark.parametrize("content, message", [
    ("{", "not valid JSON"),
    ("[1, 2]", "expected a JSON object with focal_px, cx, cy, height_m, pitch_deg"),
    ('{"focal_px": 50, "cx": 31.5, "cy": 23.5, "height_m": 0.45}', "missing field pitch_deg"),
    ('{"cx": 31.5, "cy": 23.5, "height_m": 0.45}', "missing fields focal_px, pitch_deg"),
    ('{"focal_px": "50", "cx": 31.5, "cy": 23.5, "height_m": 0.45, "pitch_deg": 12}',
     "field focal_px must be a finite number, not '50'"),
    ('{"focal_px": -5, "cx": 31.5, "cy": 23.5, "height_m": 0.45, "pitch_deg": 12}',
     "field focal_px must be positive, not -5.0"),
    ('{"focal_px": 50, "cx": 31.5, "cy": 23.5, "height_m": 0.45, "pitch_deg": 95}',
     "field pitch_deg must be in (-90, 90), not 95.0"),
    ('{"focal_px": 50, "cx": 31.5, "cy": 23.5, "height_m": 0.45, "pitch_deg": 12, '
     '"width": 320, "height": 240}', "are for 320x240 images, the frames of frames are 64x48"),
])
def test_bad_camera_files(footage, tmp_path, capsys, content, message):
    root, _ = footage
    cam = tmp_path / "cam.json"
    cam.write_text(content)
    err = fail(capsys, root / "frames", "--camera", cam, "--out", tmp_path / "o")
    assert err.startswith("bad camera parameters in " + str(cam)) or "are for" in err
    assert message in err


def test_bad_footage_inputs(footage, tmp_path, capsys):
    root, _ = footage
    assert "does not exist (give --camera)" in fail(capsys, root / "frames", "--out", tmp_path)
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video")
    assert "cannot open video" in fail(capsys, junk, "--camera", root / "camera.json",
                                       "--out", tmp_path / "o")
    assert "is a video: give its camera with --camera FILE" in fail(capsys, junk, "--out",
                                                                    tmp_path / "o")
    assert "--resize expects WxH" in fail(capsys, root / "frames", "--camera",
                                          root / "camera.json", "--resize", "64", "--out",
                                          tmp_path / "o")
    assert "no ground-truth masks" in fail(capsys, root / "frames", "--camera",
                                           root / "camera.json", "--json", "--quiet")
    few = tmp_path / "few"
    few.mkdir()
    for p in list_frames(root / "frames")[:4]:
        (few / p.name).write_bytes(p.read_bytes())
    assert "needs at least 7 frames, got 4" in fail(capsys, few, "--camera",
                                                    root / "camera.json", "--out",
                                                    tmp_path / "o", "--quiet")
    assert "no such scene directory, frame directory or video" in fail(
        capsys, tmp_path / "nothing", "--camera", root / "camera.json", "--out", tmp_path)
