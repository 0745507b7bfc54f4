"""The Amaranth obstacle pipeline against the integer model, bit for bit."""

import shutil

import numpy as np
import pytest
from amaranth.sim import Simulator

from ridgeflow.golden.fixedpoint import saturate
from ridgeflow.golden.obstacle.model import Camera, IntegerObstacleModel, ObstacleParams, quantise_flow, round_div
from ridgeflow.golden.obstacle.scene import camera_info, motion_field, scene_params
from ridgeflow.hdl.obstacle.pipeline import ObstaclePipeline
from ridgeflow.hdl.arith.round_divider import RoundDivider
from ridgeflow.hdl.obstacle.spatial_majority import SpatialMajority
from ridgeflow.hdl.obstacle.temporal_vote import TemporalVote
from ridgeflow.sim.harness.cache_dir import cache_dir
from ridgeflow.sim.harness.obstacle_run import run_obstacles_hdl

BUILD = cache_dir("verilator")
needs_verilator = pytest.mark.skipif(
    not all(shutil.which(t) for t in ("verilator", "g++", "make")),
    reason="verilator, g++ or make missing")

# Horizon inside the frame: rows 0..8 have no floor.
TINY_CAMERA = Camera(focal_px=40.0, cx=15.5, cy=11.5, height_m=1.0, pitch_deg=10.0)
# 3 x 9: the majority's maps with their partial-sum stage (more than 8 taps)
SMALL_PARAMS = ObstacleParams(spatial_size=3, spatial_width=9, spatial_min=14)


def stress_fields(camera, w, h, frames, seed=1):
    """Flow fields that take every branch of the model: ground plane with
    rotation, an obstacle, noise, invalid pixels and an invalid band (untrusted
    and re-acquired rows), out-of-range values (saturation), sky motion (down,
    and an obstacle rising above the horizon), floor rows slower than the last
    frame's ground model (disabled by the consistency test), and rows three times
    faster than the floor (their offsets capped at `offset_cap` times the last frame's model)."""
    rng = np.random.default_rng(seed)
    out = []
    for t in range(frames):
        g, rot = camera.ground_flow(w, h, speed=0.08 + 0.01 * t, yaw=0.004 * (-1) ** t)
        v = g + rot + rng.normal(0, 0.03, (h, w))
        v[h // 2:h // 2 + 5, w // 3:w // 3 + 4] += 0.6          # an obstacle
        v[2:5, 4:8] += 0.5 * (t % 2)                          # moving sky
        v[1:6, 12:22] -= 0.4                                  # rising above the horizon
        if t == 2:
            v[h - 4:] *= 0.5                                  # slower than the ground model
        valid = rng.random((h, w)) > 0.05
        valid[:, :2] = valid[:, -2:] = False
        if t == 1:
            valid[13:16, 5:] = False                          # rows without enough valid pixels
            valid[17, 3:w // 5] = False
            v[18:20] += rng.normal(0, 1.0, (2, w))            # rows the gate rejects
            v[h - 2:] += 2 * g[h - 2:]                        # 3x the floor: offsets capped
        V = quantise_flow(v)
        if t == 2:
            V[20, :5] = 3000                                  # beyond s12: saturated
            V[21, :5] = -3000
        out.append((V, valid))
    return out


def _rows_taken(camera, w, h, fields, params):
    model = IntegerObstacleModel(camera, w, h, params)
    flags = dict.fromkeys(("trusted", "untrusted", "reacquired", "no_floor", "sky_candidates",
                           "noise_measured", "capped", "no_parallax", "inconsistent",
                           "enabled"), False)
    for V, ok in fields:
        K = model.K
        r = model.step(V, ok)
        fl, R = model.floor, r.rows
        flags["trusted"] |= bool(R["trusted"][fl].any())
        flags["untrusted"] |= bool((~R["trusted"][fl]).any())
        flags["reacquired"] |= bool(R["reacquired"].any())
        flags["no_floor"] |= bool((~fl).any())
        flags["sky_candidates"] |= bool(r.candidates[~fl].any())
        flags["noise_measured"] |= bool((R["noise"] != model.NOISE_SEED).any())
        flags["capped"] |= bool(R["capped"].any())
        for j in np.nonzero(fl)[0]:
            parallax = 16 * R["offset"][j] > model.PARALLAX_K * R["noise"][j]
            flags["no_parallax"] |= not parallax
            if K is not None and parallax:
                flags["inconsistent"] |= 16 * R["offset"][j] < model.CONS * model.model_offset(K, j)
        flags["enabled"] |= bool(R["enabled"][fl].any())
    return flags


def test_stress_fields_take_every_branch():
    f = stress_fields(TINY_CAMERA, 32, 24, 3)
    assert all(_rows_taken(TINY_CAMERA, 32, 24, f, SMALL_PARAMS).values()), \
        _rows_taken(TINY_CAMERA, 32, 24, f, SMALL_PARAMS)


OLD_SMALL_PARAMS = ObstacleParams.old_design(spatial_size=3, spatial_min=5)


@pytest.mark.parametrize("stall,params", [(0.0, SMALL_PARAMS), (0.3, SMALL_PARAMS),
                                          (0.3, OLD_SMALL_PARAMS)])
def test_pysim_matches_integer_model(stall, params):
    fields = stress_fields(TINY_CAMERA, 32, 24, 3)
    r, got = run_obstacles_hdl(fields, TINY_CAMERA, params, "pysim", stall=stall, seed=5)
    assert r["mismatches"] == 0, r["first_mismatches"]
    assert any(g["mask"].any() for g in got)            # something was detected
    assert got[-1]["rho"] is not None and got[-1]["speed_k"] is not None


def scene_fields(name, frames, width=64, height=48, border=8):
    p = scene_params(name, frames=frames, width=width, height=height, supersample=2)
    valid = np.zeros((height, width), bool)
    valid[border:height - border, border:width - border] = True
    fields = [(quantise_flow(motion_field(p, t)[0][..., 1]), valid) for t in range(frames)]
    return Camera.from_dict(camera_info(p)), fields


@needs_verilator
@pytest.mark.parametrize("name,stall", [("near_obstacle", 0.0), ("near_obstacle", 0.3),
                                        ("turn_left", 0.3), ("tall_obstacle", 0.2)])
def test_verilator_matches_integer_model_on_scenes(name, stall):
    camera, fields = scene_fields(name, 4)
    r, got = run_obstacles_hdl(fields, camera, SMALL_PARAMS, "verilator", stall=stall, seed=2,
                               build_dir=BUILD)
    assert r["mismatches"] == 0, r["first_mismatches"]
    if name == "near_obstacle":
        assert all(g["mask"].any() for g in got)


@needs_verilator
def test_verilator_default_params_full_rate():
    """17x33 majority, 2 of 3; 208x156 rows are longer than the solver's step (about 162
    clocks), so the pipeline takes one pixel per clock."""
    camera, fields = scene_fields("near_obstacle", 3, 208, 156)
    r, got = run_obstacles_hdl(fields, camera, None, "verilator", build_dir=BUILD)
    assert r["mismatches"] == 0, r["first_mismatches"]
    assert r["pixels_per_clock"] >= 0.99
    assert got[-1]["mask"].any()
    r, _ = run_obstacles_hdl(stress_fields(TINY_CAMERA, 32, 24, 3), TINY_CAMERA, None,
                             "verilator", stall=0.3, build_dir=BUILD)
    assert r["mismatches"] == 0, r["first_mismatches"]


@pytest.mark.parametrize("qbits_values", [None, (1, 3, 8, 20, 24)])
def test_round_divider_matches_round_div(qbits_values):
    """Every quotient width (barrel shifters), or only the declared ones (constant shifts)."""
    rng = np.random.default_rng(7)
    cases = [(0, 1, 8), (5, 2, 8), (-5, 2, 8), (7, 2, 3), (-(1 << 30), 3, 8), (1 << 30, 1, 20),
             (123456, 7, 1), (-1, 3, 24), (3, 2, 1), ((1 << 39) - 1, 1, 24), (-(1 << 39), 1, 24),
             ((1 << 39) - 1, (1 << 20) - 1, 20), (1 << 23, 1, 24)]
    widths = qbits_values or range(0, 25)
    if qbits_values is None:                  # a quotient of no bits: 0, or the clamp
        cases += [(1, 3, 0), (-1, 3, 0), (0, 5, 0), (2, 3, 0), (-5, 2, 0), (1 << 30, 1, 0)]
    for _ in range(60):
        cases.append((int(rng.integers(-(1 << 38), 1 << 38)) >> int(rng.integers(0, 38)),
                      int(rng.integers(1, 1 << 20)) >> int(rng.integers(0, 19)) or 1,
                      int(rng.choice(widths))))
    assert all(qb in widths for _, _, qb in cases)
    dut = RoundDivider(40, 20, 24, qbits_values)

    async def bench(ctx):
        for n, d, qb in cases:
            ctx.set(dut.start, 1)
            ctx.set(dut.n, n)
            ctx.set(dut.d, d)
            ctx.set(dut.qbits, qb)
            await ctx.tick()
            ctx.set(dut.start, 0)
            cycles = 0
            while not ctx.get(dut.done):
                await ctx.tick()
                cycles += 1
            assert cycles <= max(qb, 1) + 2    # ticks after the start clock: qbits + 3 in all
            q = ctx.get(dut.q)
            if qb == 0:
                want = 0 if round_div(n, d) == 0 else (1 << 24) - 1
                assert abs(q) == want and cycles <= 3, (n, d, q, cycles)
                await ctx.tick()
                continue
            assert saturate(q, qb) == saturate(round_div(n, d), qb), (n, d, qb, q)
            if abs(round_div(n, d)) < 1 << qb:
                assert q == round_div(n, d)
            await ctx.tick()

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()


@pytest.mark.parametrize("kwargs,message", [
    (dict(camera="cam", width=64, height=48), "camera must be a ridgeflow.golden.obstacle.model.Camera"),
    (dict(width=4, height=48), "width must be between 8 and 4096, not 4"),
    (dict(width=64, height=2), "height must be between 3 and 4096, not 2"),
    (dict(camera=Camera(1.0, 31.5, 23.5, 1.0, 10.0), width=64, height=48),
     "the slope seed weight 1024 must exceed 4096"),
])
def test_parameters_are_checked(kwargs, message):
    kwargs = {"camera": TINY_CAMERA, **kwargs}
    with pytest.raises((ValueError, TypeError), match=message):
        ObstaclePipeline(**kwargs)


def test_round_divider_parameters_are_checked():
    with pytest.raises(ValueError, match="max_qbits must be a positive integer, not 0"):
        RoundDivider(40, 20, 0)
    with pytest.raises(ValueError, match=r"qbits_values must be integers in 0..24, not \(8, 25\)"):
        RoundDivider(40, 20, 24, (8, 25))
    with pytest.raises(ValueError, match=r"qbits_values must be integers in 0..24, not \(\)"):
        RoundDivider(40, 20, 24, ())


def test_temporal_vote_parameters_are_checked():
    with pytest.raises(ValueError, match="temporal k must be in 1..3, not 4"):
        TemporalVote(3, 4, 8, 8)
    with pytest.raises(ValueError, match="an on-chip history needs frames of at least 3 "
                                         "pixels, not 2x1"):
        TemporalVote(3, 2, 2, 1)
    assert TemporalVote(1, 1, 2, 1).frames == 1          # no history, no memory
    assert TemporalVote(3, 2, 2, 1, history="external").history == "external"


def test_spatial_majority_parameters_are_checked():
    from ridgeflow.hdl.obstacle.threshold import candidate_layout
    lay = candidate_layout()
    with pytest.raises(ValueError, match=r"^majority columns must be an odd integer in 1..63, "
                                         r"not 4$"):
        SpatialMajority(lay, 3, 5, 8, 8, cols=4)
    with pytest.raises(ValueError, match=r"^majority rows must be an odd integer in 1..63, "
                                         r"not 65$"):
        SpatialMajority(lay, 65, 5, 8, 8)
    with pytest.raises(ValueError, match=r"^majority need must be in 0..15, not 16$"):
        SpatialMajority(lay, 3, 16, 8, 8, cols=5)
    assert (SpatialMajority(lay, 17, 280, 64, 48, cols=33).cols,
            SpatialMajority(lay, 5, 21, 64, 48).cols) == (33, 5)


def family_fields(family, seed, width, height, frames, camera=None):
    """A scene of a family (tuning seed) at a small size, its camera, and the ``paper``
    flow core's fixed-point ``v`` and ``valid`` on it: the flow-core noise, textures and
    obstacles the detector sees in the benchmark.  ``camera`` ``(height_m, pitch_deg,
    hfov_deg)`` pins the family's camera ranges to one point (the rest of the scene is
    drawn from the family's ranges as before)."""
    import dataclasses
    from ridgeflow.golden.flow.config import CONFIGS
    from ridgeflow.golden.flow.model import FlowModel
    from ridgeflow.golden.obstacle.families import FAMILIES, draw_scene
    from ridgeflow.golden.obstacle.scene import render_image
    fam = FAMILIES[family]
    if camera is not None:
        h, pitch, hfov = camera
        fam = dataclasses.replace(fam, height_m=(h, h), pitch_deg=(pitch, pitch),
                                  hfov_deg=(hfov, hfov))
    p = draw_scene(fam, seed, width=width, height=height, frames=frames, supersample=1)
    images = [render_image(p, t) for t in range(p.frames)]
    fields = [(st.flow[..., 1].astype(np.int64), st.valid.copy())
              for _, st in FlowModel(CONFIGS["paper"], "fixed").run(images)]
    return Camera.from_dict(camera_info(p)), fields


@pytest.mark.parametrize("family,seed", [("clutter", 1), ("noise", 2)])
def test_pysim_matches_integer_model_on_family_scenes(family, seed):
    camera, fields = family_fields(family, seed, 64, 48, 9)
    r, got = run_obstacles_hdl(fields[:3], camera, SMALL_PARAMS, "pysim", stall=0.3, seed=7)
    assert r["mismatches"] == 0, r["first_mismatches"]
    assert len(got) == 3


BUSY_PARAMS = ObstacleParams(spatial_min=100, noise_scale=1.0, sky_noise_scale=1.0)
#: One camera inside the ranges of every family but geometry's: 0.4 m, pitched 18 deg,
#: a 56 deg field of view.  The families' scenes drawn with it share one Verilator model
#: (the camera is an elaboration parameter: each camera is a build of its own).
SHARED_CAMERA = (0.4, 18.0, 56.0)


@needs_verilator
@pytest.mark.parametrize("family,seed,camera", [
    ("reference", 3, SHARED_CAMERA), ("geometry", 1, None), ("texture", 4, SHARED_CAMERA),
    ("clutter", 2, SHARED_CAMERA), ("noise", 5, SHARED_CAMERA), ("empty", 0, SHARED_CAMERA)])
def test_verilator_design_params_match_on_family_scenes_with_stalls(family, seed, camera):
    """The design's 17x33 majority on the scene families' flow, with input gaps and
    output back-pressure.  At 160x120 the design's thresholds leave the masks almost
    empty; a lower noise scale and majority count keep them busy (hundreds to thousands
    of pixels a frame), so the comparison sees every stage's arithmetic.  The geometry
    family (wide camera ranges) keeps its own camera; the others are drawn with
    :data:`SHARED_CAMERA`."""
    camera, fields = family_fields(family, seed, 160, 120, 12, camera)
    r, got = run_obstacles_hdl(fields, camera, BUSY_PARAMS, "verilator", stall=0.3,
                               seed=seed, build_dir=BUILD)
    assert r["mismatches"] == 0, r["first_mismatches"]
    assert r["input_stall_cycles"] > 0 and len(got) == len(fields)
    if family != "empty":
        assert sum(int(g["mask"].sum()) for g in got) > 1000
