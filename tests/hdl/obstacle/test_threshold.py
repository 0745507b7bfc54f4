"""ResidualThreshold against the integer model's threshold, with input gaps and
back-pressure on both outputs.

:func:`threshold_reference` is the threshold of
:class:`ridgeflow.golden.obstacle.model.IntegerObstacleModel` for one row and its results:
``r = V - off - round_shift(beta X, 13)``; a floor row's candidates ``en and valid and
2 r > D``, a row without floor's ``en and valid and -2 r > D`` (``sky_fit``) or ``en and
valid and |2 r| > SIG`` (the old design), none in a row without results (``MODE_NONE``);
and the row's residual noise sums ``a = sum max(-r', 0)``, ``n`` over the valid pixels of
fitted rows (``r'`` mirrored without floor).  The row results come from the integer model
on frames that take every branch (:func:`golden_results`), so the candidates and noise
sums are also the model's own, and from random values over the ranges.
"""

import numpy as np
import pytest
from amaranth.sim import Simulator

from ridgeflow.golden.fixedpoint import round_shift, saturate
from ridgeflow.golden.obstacle.model import Camera, IntegerObstacleModel, ObstacleParams, quantise_flow
from ridgeflow.hdl.obstacle.pipeline import obstacle_constants, obstacle_widths
from ridgeflow.hdl.obstacle.solver import MODE_FLOOR, MODE_NO_FLOOR, MODE_NONE
from ridgeflow.hdl.obstacle.threshold import ResidualThreshold
from ridgeflow.sim.harness.pysim_stream import stream_sink, stream_source

CAMERA = Camera(focal_px=40.0, cx=15.5, cy=11.5, height_m=1.0, pitch_deg=10.0)
W, H = 32, 24
NEW = ObstacleParams(prefilter_taps=(1,))
OLD = ObstacleParams.old_design(prefilter_taps=(1,))


def setup(params):
    model = IntegerObstacleModel(CAMERA, W, H, params)
    return model, obstacle_widths(model), obstacle_constants(model)


def threshold_reference(v, ok, res, x0, sig, sky_fit):
    """``(pixels, rnoise)`` of one row: per pixel ``{"cand", "valid", "row_ok",
    "floor"}`` and the row's ``{"a", "n"}``, for the row results ``res`` (the fields of
    ``row_results_layout``; ``rot0 = beta X_0``, ``step = 2 beta``)."""
    V, ok = np.asarray(v, np.int64), np.asarray(ok, bool)
    X = x0 + 2 * np.arange(len(V), dtype=np.int64)
    beta = res["step"] // 2
    r = V - res["off"] - round_shift(beta * X, 13)
    mode, en = res["mode"], bool(res["en"])
    if mode == MODE_FLOOR:
        cand, below, fitted = 2 * r > res["d"], -r, True
    elif mode == MODE_NO_FLOOR:
        cand = -2 * r > res["d"] if sky_fit else np.abs(2 * r) > sig
        below, fitted = r, sky_fit
    else:
        cand, below, fitted = np.zeros(len(V), bool), r, False
    cand = cand & ok & en
    pixels = [{"cand": int(c), "valid": int(o), "row_ok": int(mode != MODE_NONE),
               "floor": int(mode == MODE_FLOOR)} for c, o in zip(cand, ok)]
    if not fitted:
        return pixels, {"a": 0, "n": 0}
    return pixels, {"a": int(np.maximum(below[ok], 0).sum()), "n": int(ok.sum())}


def golden_results(model, v, valid):
    """Per row, the results the integer model computed on the frame ``(v, valid)``
    (mode, enable, offset, normaliser, ``beta``), its candidates and its residual noise
    sums (``None`` for a row it does not fit).  Steps ``model``."""
    rprev_known = model.R_prev is not None
    r = model.step(v, valid)
    rows, out = r.rows, []
    sky_fit = model.p.sky_fit
    for j in range(model.H):
        fl = bool(model.floor[j])
        beta = int(rows["slope"][j])
        if fl:
            mode = MODE_FLOOR
        else:
            mode = MODE_NO_FLOOR if sky_fit or rprev_known else MODE_NONE
        fitted = fl or sky_fit
        res = {"mode": mode, "en": int(bool(rows["enabled"][j])) if fitted else 1,
               "off": int(rows["offset"][j]) if fitted else 0,
               "d": int(rows["norm"][j]) if fitted else model.SIG,
               "rot0": beta * -model.C2, "step": 2 * beta}
        ok = valid[j]
        rnoise = ({"a": int(np.maximum(-r.residual[j][ok], 0).sum()), "n": int(ok.sum())}
                  if fitted else {"a": 0, "n": 0})
        out.append((res, r.candidates[j].astype(int).tolist(), rnoise))
    return out


def rtl_threshold(rows, results, widths, sig, sky_fit, stall, seed):
    """``(pixels, rnoise)``: the block's output pixels (``{"cand", "valid", "row_ok",
    "floor", "sof", "eol"}``) and noise sums (``{"a", "n", "first"}``) for ``rows``
    ``[(V, ok)]`` (one frame, V in s12) and one result per row, both offered with gaps,
    both outputs held back."""
    dut = ResidualThreshold(widths, sig, sky_fit=sky_fit)
    pix = [{"v": int(v[i]), "ok": int(ok[i]), "sof": int(j == 0 and i == 0),
            "eol": int(i == len(v) - 1)} for j, (v, ok) in enumerate(rows) for i in range(len(v))]
    out = {}

    async def pix_source(ctx):
        await stream_source(ctx, dut.pix, pix, np.random.default_rng([seed, 1]), stall)

    async def results_source(ctx):
        await stream_source(ctx, dut.results, results, np.random.default_rng([seed, 2]), stall)

    async def noise_sink(ctx):
        out["rnoise"] = await stream_sink(ctx, dut.rnoise, len(rows),
                                          np.random.default_rng([seed, 3]), stall,
                                          timeout=20 * len(pix) + 100)

    async def pixel_sink(ctx):
        got = await stream_sink(ctx, dut.o, len(pix), np.random.default_rng([seed, 4]), stall,
                                timeout=20 * len(pix) + 100)
        out["pixels"] = [{**p["data"], "sof": p["sof"], "eol": p["eol"]} for p in got]

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(pix_source, background=True)
    sim.add_testbench(results_source, background=True)
    sim.add_testbench(noise_sink)
    sim.add_testbench(pixel_sink)
    sim.run()
    return out["pixels"], out["rnoise"]


def expected(rows, results, x0, sig, sky_fit):
    pixels, noise = [], []
    for j, ((v, ok), res) in enumerate(zip(rows, results)):
        p, n = threshold_reference(v, ok, res, x0, sig, sky_fit)
        pixels += [{**q, "sof": int(j == 0 and i == 0), "eol": int(i == len(v) - 1)}
                   for i, q in enumerate(p)]
        noise.append({**n, "first": int(j == 0)})
    return pixels, noise


def stress_frames(seed):
    """Three frames of a ground plane with rotation, noise, an obstacle, sky motion and a
    rising obstacle above the horizon, invalid pixels and saturated values."""
    rng = np.random.default_rng(seed)
    out = []
    for t in range(3):
        g, rot = CAMERA.ground_flow(W, H, speed=0.08 + 0.01 * t, yaw=0.004 * (-1) ** t)
        v = g + rot + rng.normal(0, 0.03, (H, W))
        v[H // 2:H // 2 + 5, W // 3:W // 3 + 4] += 0.6
        v[2:5, 4:8] += 0.5 * (t % 2)
        v[1:6, 12:22] -= 0.4
        valid = rng.random((H, W)) > 0.05
        valid[:, :2] = valid[:, -2:] = False
        V = quantise_flow(v)
        V[20, :5], V[21, :5] = 3000, -3000
        out.append((V.astype(np.int64), valid))
    return out


@pytest.mark.parametrize("params", [NEW, OLD], ids=["sky_fit", "old_design"])
@pytest.mark.parametrize("stall", [0.0, 0.3])
def test_threshold_matches_integer_model(params, stall):
    """The model's own row results on its third frame: the model's candidates and
    residual noise sums, row by row."""
    model, widths, consts = setup(params)
    frames = stress_frames(4)
    for v, valid in frames[:2]:
        golden_results(model, v, valid)
    v, valid = frames[2]
    rows_golden = golden_results(model, v, valid)
    V = saturate(v, 12)
    rows = [(V[j], valid[j]) for j in range(H)]
    results = [res for res, _, _ in rows_golden]
    pixels, rnoise = rtl_threshold(rows, results, widths, consts["SIG"], params.sky_fit,
                                   stall, seed=3)
    assert (pixels, rnoise) == expected(rows, results, consts["X0"], consts["SIG"],
                                        params.sky_fit)
    assert [[p["cand"] for p in pixels[j * W:(j + 1) * W]] for j in range(H)] == \
        [c for _, c, _ in rows_golden]
    assert [{"a": n["a"], "n": n["n"]} for n in rnoise] == [n for _, _, n in rows_golden]
    assert any(p["cand"] for p in pixels)


@pytest.mark.parametrize("sky_fit", [True, False])
@pytest.mark.parametrize("stall,seed", [(0.0, 1), (0.3, 2), (0.6, 3)])
def test_threshold_matches_reference_on_random_results(sky_fit, stall, seed):
    """Random results over the ranges (every mode, enabled or not), rows of any length;
    some normalisers exactly at a pixel's ``2 r`` (the strict comparison)."""
    model, widths, consts = setup(NEW if sky_fit else OLD)
    rng = np.random.default_rng(seed)
    rows, results = [], []
    for j, length in enumerate((W, 1, 3, 17, W, 6, W, 9)):
        V = saturate(rng.integers(-2500, 2500, length), 12)
        ok = rng.random(length) > 0.2
        beta = int(rng.integers(-(1 << 19), 1 << 19))
        off = int(rng.integers(-1000, 1000))
        res = {"mode": [MODE_FLOOR, MODE_NO_FLOOR, MODE_NONE][j % 3],
               "en": int(rng.random() < 0.8), "off": off,
               "d": int(rng.integers(0, 3000)), "rot0": beta * consts["X0"], "step": 2 * beta}
        if j % 2:
            X = consts["X0"] + 2 * np.arange(length)
            r2 = 2 * (V - off - round_shift(beta * X, 13))
            res["d"] = int(abs(rng.choice(r2)))
        rows.append((V, ok))
        results.append(res)
    pixels, rnoise = rtl_threshold(rows, results, widths, consts["SIG"], sky_fit, stall, seed)
    assert (pixels, rnoise) == expected(rows, results, consts["X0"], consts["SIG"], sky_fit)
