"""Synthetic obstacle scenes: geometry, exact flow, masks, rendering, files, CLI."""

import json
import math

import cv2
import numpy as np
import pytest

from ridgeflow.golden.obstacle import scene as S
from ridgeflow.golden.io.flo import read_flo
from ridgeflow.sim.cli import main as cli

W, H = 64, 48                      # test size; ready-made scenes are 320x240


def small(name, **kw):
    kw.setdefault("frames", 4)
    kw.setdefault("supersample", 2)
    return S.scene_params(name, width=W, height=H, **kw)


def floor_grid(p, t, step=4):
    """Pixel centres on a grid that see the floor: (rows, cols) index arrays."""
    g = S.pixel_geometry(p, t)
    rr, cc = np.mgrid[0:p.height:step, 0:p.width:step]
    keep = g.labels[rr, cc] == S.LABEL_FLOOR
    return rr[keep], cc[keep]


# --------------------------------------------------------------------------
# Geometry: the exact flow against the spec's ground-plane model
# --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["no_obstacle", "straight", "turn_left", "turn_right"])
@pytest.mark.parametrize("size", [(64, 48), (320, 240)])
def test_floor_flow_matches_spec_formula(name, size):
    """Central-difference flow = instantaneous model up to small-motion terms.

    The difference is third order in the motion (relative size about
    (V/Z)^2 + w^2 < 1e-3 here), so the tolerance is 1e-3 of the largest floor
    flow plus 1e-3 relative.
    """
    p = S.scene_params(name, width=size[0], height=size[1], frames=6)
    t = 3
    flow, _ = S.motion_field(p, t)
    rows, cols = floor_grid(p, t, step=max(1, size[0] // 32))
    assert rows.size > 200
    assert len(set(rows)) > 10 and len(set(cols)) > 10
    cx, cy = p.principal_point
    u, v = S.ground_plane_flow(cols - cx, rows - cy, p.f, p.height_m, p.theta,
                               p.speed, p.yaw)
    fu, fv = flow[rows, cols, 0], flow[rows, cols, 1]
    scale = max(np.abs(v).max(), np.abs(u).max())
    np.testing.assert_allclose(fv, v, rtol=1e-3, atol=1e-3 * scale)
    np.testing.assert_allclose(fu, u, rtol=1e-3, atol=1e-3 * scale)
    # v is the spec's formula, written out independently here
    s = (rows - cy) * math.cos(p.theta) + p.f * math.sin(p.theta)
    v_spec = p.speed / (p.f * p.height_m) * s ** 2 - p.yaw / p.f * s * (cols - cx)
    np.testing.assert_allclose(fv, v_spec, rtol=1e-3, atol=1e-3 * scale)


def test_sign_conventions():
    p0 = S.scene_params("no_obstacle", frames=3)
    pr = S.scene_params("turn_right", frames=3, boxes=())
    f0, _ = S.motion_field(p0, 1)
    fr, _ = S.motion_field(pr, 1)
    rows, cols = floor_grid(p0, 1, step=8)
    cx, _ = p0.principal_point
    x = cols - cx
    assert pr.yaw > 0 and (f0[rows, cols, 1] > 0).all()          # forward: floor moves down
    dv = fr[rows, cols, 1] - f0[rows, cols, 1]                       # rotation part of v
    assert (np.sign(dv[np.abs(x) > 5]) == -np.sign(x[np.abs(x) > 5])).all()
    assert (fr[rows, cols, 0] < f0[rows, cols, 0]).all()            # turning right: scene moves left
    # the horizon is at y = -f tan(pitch): floor just below, sky just above
    g = S.pixel_geometry(p0, 0)
    yh = p0.principal_point[1] - p0.f * math.tan(p0.theta)
    assert (g.labels[int(math.ceil(yh)) + 1] == S.LABEL_FLOOR).all()
    assert (g.labels[int(math.floor(yh)) - 1] == S.LABEL_SKY).all()


def test_varying_speed_and_yaw():
    n = 6
    speed = tuple(0.010 + 0.001 * k for k in range(n))
    yaw = tuple(0.004 * k for k in range(n))
    p = S.SceneParams(width=W, height=H, frames=n, speed=speed, yaw=yaw, supersample=2)
    assert S.camera_info(p)["speed_m_per_frame"] == list(speed)
    # constant lists give exactly the scalar scene
    pc = p.replace(speed=(0.012,) * n, yaw=(0.01,) * n)
    ps = p.replace(speed=0.012, yaw=0.01)
    np.testing.assert_array_equal(S.motion_field(pc, 2)[0], S.motion_field(ps, 2)[0])
    # the central flow at t follows the mean motion of the segments t-1 -> t and
    # t -> t+1, up to a second-order term in the change of motion (~ dV/Z: 1 %)
    t = 3
    flow, _ = S.motion_field(p, t)
    rows, cols = floor_grid(p, t, step=2)
    cx, cy = p.principal_point
    u, v = S.ground_plane_flow(cols - cx, rows - cy, p.f, p.height_m, p.theta,
                               (speed[t - 1] + speed[t]) / 2, (yaw[t - 1] + yaw[t]) / 2)
    np.testing.assert_allclose(flow[rows, cols, 1], v, rtol=1e-2, atol=1e-2 * np.abs(v).max())


def test_static_points_reproject_consistently():
    """A point seen at frame t, projected into t+1, is seen there at that position."""
    p = small("turn_right", frames=5)
    t = 2
    g = S.pixel_geometry(p, t)
    flow, mask = S.motion_field(p, t)
    sel = g.labels > 0
    pts = g.points[sel]
    for k in (t - 1, t + 1):
        col, row, z = S.project(p, k, pts)
        assert (z > 0).all()
        gk = S.pixel_geometry(p, k, col, row)
        # the same surface, the same point (except where it is hidden at frame k)
        same = gk.labels == g.labels[sel]
        assert same.mean() > 0.97
        np.testing.assert_allclose(gk.points[same], pts[same], atol=1e-9)
    # the flow is the central difference of those projections
    c1, r1, _ = S.project(p, t + 1, pts)
    c0, r0, _ = S.project(p, t - 1, pts)
    np.testing.assert_allclose(flow[sel, 0], (c1 - c0) / 2, atol=1e-5)
    np.testing.assert_allclose(flow[sel, 1], (r1 - r0) / 2, atol=1e-5)
    # projection at frame t gives back the pixel centres
    col, row, _ = S.project(p, t, pts)
    rr, cc = np.nonzero(sel)
    np.testing.assert_allclose(col, cc, atol=1e-9)
    np.testing.assert_allclose(row, rr, atol=1e-9)


@pytest.mark.parametrize("name", ["no_obstacle", "turn_left", "straight"])
def test_flow_explains_temporal_differences_of_the_render(name):
    """Brightness constancy: -I_t = I_x u + I_y v on the floor (small flows at 64x48)."""
    p = small(name, frames=5)
    t = 2
    ims = [cv2.GaussianBlur(S.render_image(p, k).astype(np.float64), (0, 0), 1.0)
           for k in (t - 1, t, t + 1)]
    flow, _ = S.motion_field(p, t)
    g = S.pixel_geometry(p, t)
    ix = cv2.Sobel(ims[1], cv2.CV_64F, 1, 0, ksize=3) / 8
    iy = cv2.Sobel(ims[1], cv2.CV_64F, 0, 1, ksize=3) / 8
    it = (ims[2] - ims[0]) / 2
    sel = np.zeros((H, W), bool)
    sel[4:-4, 4:-4] = True
    sel &= g.labels == S.LABEL_FLOOR
    pred = -(ix * flow[..., 0] + iy * flow[..., 1])
    a, b = pred[sel], it[sel]
    slope = (a @ b) / (a @ a)
    assert 0.85 < slope < 1.2
    assert np.corrcoef(a, b)[0, 1] > 0.93
    # warping frame t+1 back along the exact motion removes most of the difference
    c1, r1, _ = S.project(p, t + 1, g.points, g.is_point.astype(float))
    warped = cv2.remap(ims[2].astype(np.float32), c1.astype(np.float32),
                       r1.astype(np.float32), cv2.INTER_CUBIC)
    assert np.abs(warped - ims[1])[sel].mean() < 0.4 * np.abs(ims[2] - ims[1])[sel].mean()


# --------------------------------------------------------------------------
# Obstacle masks
# --------------------------------------------------------------------------

def _inside_convex(points2d, rows, cols):
    hull = cv2.convexHull(points2d.astype(np.float32)).reshape(-1, 2).astype(np.float64)
    inside = np.ones(rows.shape, bool)
    near = np.zeros(rows.shape, bool)
    n = len(hull)
    sgn = None
    for i in range(n):
        (x0, y0), (x1, y1) = hull[i], hull[(i + 1) % n]
        cross = (x1 - x0) * (rows - y0) - (y1 - y0) * (cols - x0)
        if sgn is None:
            sgn = np.sign(np.sum((x1 - x0) * (hull[:, 1] - y0) - (y1 - y0) * (hull[:, 0] - x0)))
        dist = sgn * cross / math.hypot(x1 - x0, y1 - y0)
        inside &= dist >= 0
        near |= np.abs(dist) < 1e-6
    return inside, near


@pytest.mark.parametrize("name", ["straight", "turn_left", "tall_obstacle", "near_obstacle"])
def test_mask_is_where_the_projected_boxes_are(name):
    p = S.scene_params(name, width=160, height=120, frames=3)
    t = 1
    _, mask = S.motion_field(p, t)
    rr, cc = np.mgrid[0:p.height, 0:p.width].astype(np.float64)
    union = np.zeros(mask.shape, bool)
    edge = np.zeros(mask.shape, bool)
    for box in p.boxes:
        col, row, z = S.project(p, t, box.corners())
        assert (z > 0).all()
        inside, near = _inside_convex(np.stack([col, row], axis=1), rr, cc)
        union |= inside
        edge |= near
    assert mask.any()
    assert ((mask == union) | edge).all()


def test_tall_box_is_visible_above_the_horizon():
    p = S.scene_params("tall_obstacle", frames=2)
    _, mask = S.motion_field(p, 0)
    yh = p.principal_point[1] - p.f * math.tan(p.theta)
    assert p.boxes[0].height > p.height_m
    assert mask[: int(yh) - 5].any()


def test_no_obstacle_scene_has_empty_masks():
    p = small("no_obstacle", frames=3)
    _, _, masks = S.render_scene(p)
    assert len(masks) == 3 and all(m.dtype == bool and not m.any() for m in masks)


@pytest.mark.parametrize("name", [n for n in S.SCENES if n != "no_obstacle"])
def test_ready_made_scenes_keep_obstacles_in_view_and_flow_small(name):
    """At 320x240: floor flow below 4 px/frame (v), obstacles visible all along."""
    p = S.scene_params(name)
    assert p.frames == 20 and (p.width, p.height) == (320, 240)
    assert 0.3 <= p.height_m <= 0.5 and 10 <= p.pitch_deg <= 20
    for t in (0, p.frames - 1):
        flow, mask = S.motion_field(p, t)
        floor = S.pixel_geometry(p, t).labels == S.LABEL_FLOOR
        assert np.abs(flow[..., 1][floor]).max() < 4.0
        assert np.hypot(flow[..., 0], flow[..., 1])[floor].max() < 6.0
        assert mask.sum() > 100


# --------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------

def test_render_types_sizes_and_determinism():
    p = small("straight", frames=3)
    frames, flows, masks = S.render_scene(p)
    assert len(frames) == len(flows) == len(masks) == 3
    for im, fl, m in zip(frames, flows, masks):
        assert im.dtype == np.uint8 and im.shape == (H, W)
        assert fl.dtype == np.float32 and fl.shape == (H, W, 2) and np.isfinite(fl).all()
        assert m.dtype == bool and m.shape == (H, W)
    again = S.render_image(p, 1)
    np.testing.assert_array_equal(again, frames[1])
    other = S.render_image(p.replace(seed=1), 1)
    assert np.abs(other.astype(int) - frames[1]).mean() > 5
    assert not np.array_equal(frames[0], frames[1])          # it moves
    noisy = S.render_image(p.replace(noise_std=2.0), 1)
    assert 0.5 < np.abs(noisy.astype(int) - frames[1]).mean() < 3


def test_floor_is_textured_everywhere_below_the_horizon():
    p = small("no_obstacle", frames=2)
    im = S.render_image(p, 0).astype(np.float64)
    labels = S.pixel_geometry(p, 0).labels
    gx = cv2.Sobel(im, cv2.CV_64F, 1, 0, ksize=3) / 8
    gy = cv2.Sobel(im, cv2.CV_64F, 0, 1, ksize=3) / 8
    floor_rows = np.nonzero((labels == S.LABEL_FLOOR).all(axis=1))[0]
    assert floor_rows[0] < H // 3
    for r0 in range(floor_rows[0] + 1, H - 4, 4):
        band = (slice(r0, r0 + 4), slice(1, -1))
        assert (gx[band] ** 2 + gy[band] ** 2).mean() > 25, r0     # grey levels^2 per px^2
        assert im[r0:r0 + 4].std() > 5
    assert (gx[H // 2:-1, 1:-1] ** 2).mean() > 10                   # not only along y
    # above the horizon: a uniform grey sky
    sky = labels == S.LABEL_SKY
    assert sky[:3].all() and (im[:3] == S.SKY_GREY).all()


def test_supersampling_converges():
    p = small("straight", frames=2, supersample=4)
    a = S.render_image(p, 0).astype(int)
    b = S.render_image(p.replace(supersample=8), 0).astype(int)
    assert np.abs(a - b).mean() < 1.5


def test_backdrop_wall_is_neither_floor_nor_obstacle():
    p = small("straight", frames=2, backdrop_m=8.0)
    g = S.pixel_geometry(p, 0)
    _, mask = S.motion_field(p, 0)
    wall = g.labels == S.LABEL_WALL
    assert wall[:5].all() and not mask[wall].any()
    np.testing.assert_allclose(g.points[wall][:, 2], 8.0)
    im = S.render_image(p, 0)
    assert im[:5].std() > 5                                           # textured


# --------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------

@pytest.mark.parametrize("kw, message", [
    ({"width": 5}, "width must be an integer >= 8, not 5"),
    ({"frames": 0}, "frames must be an integer >= 1, not 0"),
    ({"height_m": -0.4}, "height_m must be a positive finite number, not -0.4"),
    ({"pitch_deg": 95}, "pitch_deg must be a number in (-90, 90), not 95"),
    ({"frames": 3, "speed": (0.01, 0.02)},
     "speed must be a finite number or a sequence of 3 finite numbers, not (0.01, 0.02)"),
    ({"yaw": float("nan")},
     "yaw must be a finite number or a sequence of 20 finite numbers, not nan"),
    ({"supersample": 9}, "supersample must be an integer in 1..8, not 9"),
    ({"boxes": [(1, 2, 3, 4, 5)]}, "boxes must be a sequence of Box, not [(1, 2, 3, 4, 5)]"),
    ({"boxes": [S.Box(0, 0.1, 1, 1, 1)]}, "the camera enters box 0 at frame -1"),
])
def test_parameter_errors(kw, message):
    with pytest.raises(ValueError) as exc:
        S.SceneParams(**kw)
    assert str(exc.value) == message


def test_box_and_scene_name_errors():
    with pytest.raises(ValueError, match=r"^box height must be a positive finite number, not 0$"):
        S.Box(0, 2, 0.3, 0.3, 0)
    with pytest.raises(ValueError, match=r"^unknown scene 'nope'; choose from straight, "):
        S.scene_params("nope")
    assert {"straight", "turn_left", "turn_right", "near_obstacle", "far_obstacle",
            "no_obstacle"} <= set(S.scene_names())


# --------------------------------------------------------------------------
# Files and the command line
# --------------------------------------------------------------------------

CAMERA_KEYS = ("focal_px", "cx", "cy", "height_m", "pitch_deg", "speed_m_per_frame",
               "yaw_rad_per_frame", "width", "height", "frames", "obstacles")


def check_scene_dir(d, p):
    info = json.loads((d / "camera.json").read_text())
    for k in CAMERA_KEYS:
        assert k in info, k
    assert (info["width"], info["height"], info["frames"]) == (p.width, p.height, p.frames)
    assert info["focal_px"] == pytest.approx(p.f)
    assert info["pitch_deg"] == p.pitch_deg and info["yaw_rad_per_frame"] == p.yaw
    assert len(info["obstacles"]) == len(p.boxes)
    for t in range(p.frames):
        im = cv2.imread(str(d / f"frame{t:04d}.png"), cv2.IMREAD_UNCHANGED)
        assert im.dtype == np.uint8 and im.shape == (p.height, p.width)
        flow = read_flo(d / "flow" / f"frame{t:04d}.flo")
        assert flow.shape == (p.height, p.width, 2)
        m = cv2.imread(str(d / "masks" / f"frame{t:04d}.png"), cv2.IMREAD_UNCHANGED)
        assert m.shape == (p.height, p.width) and set(np.unique(m)) <= {0, 255}
    assert not (d / f"frame{p.frames:04d}.png").exists()
    return info


def test_write_scene(tmp_path):
    p = small("turn_left", frames=2)
    S.write_scene(tmp_path / "s", p)
    info = check_scene_dir(tmp_path / "s", p)
    assert info["obstacles"][0] == {"x_m": -0.9, "z_m": 2.0, "width_m": 0.3,
                                    "depth_m": 0.3, "height_m": 0.3}
    img, flow, mask = S.render_frame(p, 1)
    np.testing.assert_array_equal(read_flo(tmp_path / "s" / "flow" / "frame0001.flo"), flow)
    np.testing.assert_array_equal(cv2.imread(str(tmp_path / "s" / "frame0001.png"), 0), img)
    np.testing.assert_array_equal(cv2.imread(str(tmp_path / "s" / "masks" / "frame0001.png"), 0),
                                  np.where(mask, 255, 0))


@pytest.fixture
def scene_cli(monkeypatch):
    if "ridgeflow.sim.cli.cmd_scene" not in cli.COMMAND_MODULES:
        monkeypatch.setattr(cli, "COMMAND_MODULES", cli.COMMAND_MODULES + ["ridgeflow.sim.cli.cmd_scene"])
    return cli.main


SMALL_ARGS = ["--width", str(W), "--height", str(H), "--frames", "2", "--supersample", "2",
              "--quiet"]


def test_cli_all_scenes(tmp_path, scene_cli, capsys):
    assert scene_cli(["scene", "--out", str(tmp_path), *SMALL_ARGS]) == 0
    for name in S.SCENES:
        check_scene_dir(tmp_path / name, small(name, frames=2))
    assert "wrote 7 scenes" in capsys.readouterr().out


def test_cli_one_scene_and_custom(tmp_path, scene_cli):
    assert scene_cli(["scene", "--out", str(tmp_path / "a"), "--name", "near_obstacle",
                      "--seed", "3", *SMALL_ARGS]) == 0
    check_scene_dir(tmp_path / "a", small("near_obstacle", frames=2, seed=3))
    assert scene_cli(["scene", "--out", str(tmp_path / "b"), "--height-m", "0.35",
                      "--pitch-deg", "15", "--speed", "0.01", "--yaw", "-0.005",
                      "--box", "0.2,2.5,0.3,0.3,0.4", "--box=-0.5,3,0.2,0.2,0.2",
                      *SMALL_ARGS]) == 0
    p = S.SceneParams(width=W, height=H, frames=2, supersample=2, height_m=0.35,
                      pitch_deg=15, speed=0.01, yaw=-0.005,
                      boxes=(S.Box(0.2, 2.5, 0.3, 0.3, 0.4), S.Box(-0.5, 3, 0.2, 0.2, 0.2)))
    info = check_scene_dir(tmp_path / "b", p)
    assert info["height_m"] == 0.35 and info["speed_m_per_frame"] == 0.01
    assert cv2.imread(str(tmp_path / "b" / "masks" / "frame0000.png"), 0).any()


@pytest.mark.parametrize("argv, message", [
    (["--name", "nope"], "unknown scene 'nope'; choose from straight, "),
    (["--box", "1,2,3"], "--box expects X,Z,W,D,H (five numbers in metres), not '1,2,3'"),
    (["--box", "0,2,0.3,0.3,-1"], "--box 0,2,0.3,0.3,-1: box height must be a positive"),
    (["--pitch-deg", "100"], "pitch_deg must be a number in (-90, 90), not 100.0"),
    (["--width", "4"], "width must be an integer >= 8, not 4"),
])
def test_cli_errors(tmp_path, scene_cli, capsys, argv, message):
    assert scene_cli(["scene", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ridgeflow: error: " + message) and "\n" not in err


# --------------------------------------------------------------------------
# Floor textures, background, flicker; scene families on the command line
# --------------------------------------------------------------------------

@pytest.mark.parametrize("texture", S.FLOOR_TEXTURES)
def test_floor_textures_render_textured_floors(texture):
    p = small("no_obstacle", frames=1, floor_texture=texture)
    img = S.render_image(p, 0).astype(float)
    floor = S.pixel_geometry(p, 0).labels == S.LABEL_FLOOR
    assert 3 < img[floor].std() < 60 and abs(img[floor].mean() - 128) < 25
    if texture != "pink":
        assert not np.array_equal(img, S.render_image(small("no_obstacle", frames=1), 0))


def test_directional_grass_varies_across_more_than_along():
    p = S.SceneParams(width=160, height=120, frames=1, supersample=2, pitch_deg=60,
                      height_m=1.0, floor_texture="grass")
    img = S.render_image(p, 0).astype(float)[60:, 40:120]     # near the image centre
    gx = np.abs(np.diff(img, axis=1)).mean()
    gy = np.abs(np.diff(img, axis=0)).mean()
    assert gx > 1.5 * gy                    # streaks along the direction of travel


def test_far_background_is_textured_and_moves_only_with_rotation():
    p = small("turn_left", frames=3, background="far")
    img = S.render_image(p, 1).astype(float)
    sky = S.pixel_geometry(p, 1).labels == S.LABEL_SKY
    assert sky.sum() > 100 and img[sky].std() > 5
    assert S.render_image(small("turn_left", frames=3), 1)[sky].std() < 1
    flow, _ = S.motion_field(p, 1)
    flow_sky, _ = S.motion_field(small("turn_left", frames=3), 1)
    np.testing.assert_array_equal(flow, flow_sky)        # points at infinity either way


def test_gain_flicker_scales_each_frame():
    a = small("no_obstacle", frames=3)
    b = small("no_obstacle", frames=3, gain_flicker=0.05)
    ratios = [S.render_image(b, t).mean() / S.render_image(a, t).mean() for t in range(3)]
    assert all(abs(r - 1) < 0.2 for r in ratios) and np.ptp(ratios) > 0.005
    assert S.render_image(b, 1).tolist() == S.render_image(b, 1).tolist()   # deterministic


@pytest.mark.parametrize("kw, message", [
    ({"floor_texture": "moss"}, "floor_texture must be one of pink, fine, coarse, "
                                "low_contrast, grass, tarmac, not 'moss'"),
    ({"background": "clouds"}, "background must be one of sky, far, not 'clouds'"),
    ({"gain_flicker": -0.1}, "gain_flicker must be a number in [0, 0.5), not -0.1"),
])
def test_new_parameter_errors(kw, message):
    with pytest.raises(ValueError) as exc:
        S.SceneParams(**kw)
    assert str(exc.value) == message


def test_cli_family_scenes(tmp_path, scene_cli, capsys):
    from ridgeflow.golden.obstacle.families import draw_scene
    args = ["--width", str(W), "--height", str(H), "--frames", "2", "--supersample", "1",
            "--quiet"]
    assert scene_cli(["scene", "--out", str(tmp_path / "one"), "--family", "noise",
                      "--seed", "5", *args]) == 0
    info = check_scene_dir(tmp_path / "one", draw_scene("noise", 5, width=W, height=H,
                                                          frames=2, supersample=1))
    assert info["seed"] == 5
    assert "family noise" in capsys.readouterr().out
    assert scene_cli(["scene", "--out", str(tmp_path / "set"), "--family", "empty",
                      "--seed-set", "tuning", *args]) == 0
    assert sorted(d.name for d in (tmp_path / "set").iterdir()) == \
        [f"empty-{s:04d}" for s in range(8)]


@pytest.mark.parametrize("argv, message", [
    (["--family", "nope"], "unknown scene family 'nope'; choose from reference, "),
    (["--family", "noise", "--name", "straight"], "give --name or --family, not both"),
    (["--family", "noise", "--pitch-deg", "10"], "--family draws its own scene parameters; "
                                                 "drop --pitch-deg"),
    (["--seed-set", "tuning"], "--seed-set needs --family"),
])
def test_cli_family_errors(tmp_path, scene_cli, capsys, argv, message):
    assert scene_cli(["scene", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ridgeflow: error: " + message) and "\n" not in err
