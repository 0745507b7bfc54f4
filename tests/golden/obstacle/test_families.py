"""Scene families: deterministic draws that stay inside their ranges, and the seed sets."""

import math

import numpy as np
import pytest

from ridgeflow.golden.obstacle import families as F
from ridgeflow.golden.obstacle.scene import (FLOOR_TEXTURES, LABEL_BOX0, SceneParams,
                                             camera_info, pixel_geometry, render_image)


def test_seed_sets_are_fixed_and_disjoint():
    tuning, held = F.seed_set("tuning", "noise"), F.seed_set("held-out", "noise")
    assert tuning == tuple(range(8)) and held == tuple(range(1000, 1008))
    assert F.seed_set("held-out", "reference") == tuple(range(1000, 1024))
    assert F.seed_set("tuning") == tuple(range(24))
    assert not set(tuning) & set(held)
    with pytest.raises(ValueError, match="^unknown seed set 'x'; choose from tuning, held-out$"):
        F.seed_set("x")


def test_draws_are_deterministic_and_differ_by_seed():
    a, b = F.draw_scene("reference", 3), F.draw_scene("reference", 3)
    assert a == b
    assert F.draw_scene("reference", 4) != a
    assert F.draw_scene("geometry", 3) != a


@pytest.mark.parametrize("name", list(F.FAMILIES))
def test_every_family_draws_valid_scenes_in_its_ranges(name):
    fam = F.FAMILIES[name]
    for seed in F.seed_set("tuning", name) + F.seed_set("held-out", name):
        p = F.draw_scene(name, seed)
        assert isinstance(p, SceneParams) and p.frames == fam.frames
        assert fam.height_m[0] <= p.height_m <= fam.height_m[1]
        assert fam.pitch_deg[0] <= p.pitch_deg <= fam.pitch_deg[1]
        hfov = math.degrees(2 * math.atan(p.width / 2 / p.f))
        assert fam.hfov_deg[0] - 1e-9 <= hfov <= fam.hfov_deg[1] + 1e-9
        assert all(abs(y) <= fam.yaw_max + 1e-12 for y in p.yaws())
        assert p.floor_texture in fam.textures and p.background in fam.backgrounds
        assert fam.obstacles[0] <= len(p.boxes) <= fam.obstacles[1]
        assert p.noise_std <= fam.noise_std[1] and p.gain_flicker <= fam.gain_flicker[1]
        if fam.speed_m is not None:
            assert fam.speed_m[0] <= p.speeds()[0] <= fam.speed_m[1]
        else:                               # the bottom row's floor flow is in range
            th = math.radians(p.pitch_deg)
            s = (p.height - 1) / 2 * math.cos(th) + p.f * math.sin(th)
            v = p.speeds()[0] * s * s / (p.f * p.height_m)
            assert fam.v_bottom_px[0] - 1e-9 <= v <= fam.v_bottom_px[1] + 1e-9
        for i, b in enumerate(p.boxes):     # footprints do not overlap
            for c in p.boxes[i + 1:]:
                assert (abs(b.x - c.x) >= (b.width + c.width) / 2
                        or abs(b.z - c.z) >= (b.depth + c.depth) / 2)


def test_families_span_the_issue_ranges():
    """Across the tuning seeds of all families: the ranges of issue 14 and beyond."""
    draws = [F.draw_scene(n, s) for n in F.FAMILIES for s in F.seed_set("tuning", n)]
    h = [p.height_m for p in draws]
    pitch = [p.pitch_deg for p in draws]
    assert min(h) < 0.3 and max(h) > 0.8 and min(pitch) < 9 and max(pitch) > 22
    yaws = [y for p in draws for y in p.yaws()]
    assert min(yaws) < -0.005 and max(yaws) > 0.005
    assert {p.floor_texture for p in draws} == set(FLOOR_TEXTURES)
    assert {p.background for p in draws} == {"sky", "far"}
    assert any(p.backdrop_m is not None for p in draws)
    assert max(p.noise_std for p in draws) > 2.5 and max(p.gain_flicker for p in draws) > 0.015
    assert any(not p.boxes for p in draws) and max(len(p.boxes) for p in draws) == 4
    assert any(b.height > p.height_m for p in draws for b in p.boxes)       # above the horizon
    assert any(b.width > 1.4 and b.height < 0.3 for p in draws for b in p.boxes)   # kerbs


def test_obstacles_are_in_view():
    for seed in F.seed_set("tuning", "reference"):
        p = F.draw_scene("reference", seed, width=80, height=60, frames=2)
        labels = pixel_geometry(p, 0).labels
        seen = {int(lab) - LABEL_BOX0 for lab in np.unique(labels) if lab >= LABEL_BOX0}
        assert len(seen) >= max(1, len(p.boxes) - 1), (seed, p.boxes)


def test_rendered_family_scene_and_camera_info():
    p = F.draw_scene("noise", 1, width=64, height=48, frames=2, supersample=1)
    img = render_image(p, 1)
    assert img.shape == (48, 64) and img.dtype == np.uint8
    info = camera_info(p)
    assert info["floor_texture"] == p.floor_texture and info["gain_flicker"] == p.gain_flicker
    assert info["noise_std"] > 0


def test_names_and_errors():
    assert F.scene_name("clutter", 7) == "clutter-0007"
    assert F.parse_scene_name("clutter-0007") == ("clutter", 7)
    assert F.parse_scene_name("nope-1") is None
    with pytest.raises(ValueError, match="^unknown scene family 'x'; choose from reference, "):
        F.draw_scene("x", 0)
    with pytest.raises(ValueError, match="^seed must be a non-negative integer, not -1$"):
        F.draw_scene("reference", -1)
