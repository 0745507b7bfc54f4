"""RowGate against the integer model's row gate, with input gaps and back-pressure.

:func:`gate_reference` is the gate of :class:`ridgeflow.golden.obstacle.model.IntegerObstacleModel`
for one row and given gate parameters: ``V = sat12(v)``, ``X = X_0 + 2 i``, ``e = V - P -
round_shift(Bp X, 13)``, an inlier a valid pixel with ``lo <= 16 e <= hi``; the sums over
the inliers and over every valid pixel.  The gate parameters come from the integer model
itself on frames that take every branch (:func:`golden_gates`: its priors ``P``, ``Bp``
and the bounds from its noise), so the inlier counts are also the model's own
(``n_inliers``, ``n_valid``), and from random values for the rest of the ranges.
"""

import numpy as np
import pytest
from amaranth.sim import Simulator

from ridgeflow.golden.fixedpoint import round_shift, saturate
from ridgeflow.golden.obstacle.model import Camera, IntegerObstacleModel, ObstacleParams, quantise_flow
from ridgeflow.hdl.obstacle.gate import RowGate
from ridgeflow.hdl.obstacle.pipeline import obstacle_constants, obstacle_widths
from ridgeflow.sim.harness.pysim_stream import stream_sink, stream_source, to_python

CAMERA = Camera(focal_px=40.0, cx=15.5, cy=11.5, height_m=1.0, pitch_deg=10.0)
W, H = 32, 24
PARAMS = ObstacleParams(prefilter_taps=(1,))
MODEL = IntegerObstacleModel(CAMERA, W, H, PARAMS)
WIDTHS, CONSTS = obstacle_widths(MODEL), obstacle_constants(MODEL)
X0 = CONSTS["X0"]


def gate_reference(v, ok, gate):
    """``(pix, sums)`` of one row: the stored pixels ``{"v", "ok"}`` and the row's sums
    (the fields of ``row_sums_layout``) for the gate ``{"p", "bp", "lo", "hi"}``."""
    V = saturate(np.asarray(v, np.int64), 12)
    ok = np.asarray(ok, bool)
    X = X0 + 2 * np.arange(len(V), dtype=np.int64)
    e = V - gate["p"] - round_shift(gate["bp"] * X, 13)
    inl = ok & (16 * e >= gate["lo"]) & (16 * e <= gate["hi"])
    pix = [{"v": int(a), "ok": int(b)} for a, b in zip(V, ok)]
    sums = {"n": int(inl.sum()), "sx": int(X[inl].sum()), "sxx": int((X[inl] ** 2).sum()),
            "sv": int(V[inl].sum()), "sxv": int((X[inl] * V[inl]).sum()),
            "na": int(ok.sum()), "sxa": int(X[ok].sum()), "sva": int(V[ok].sum()),
            "p": gate["p"]}
    return pix, sums


def golden_gates(model, v, valid):
    """Per row, the gate the integer model used on the frame ``(v, valid)`` (its prior,
    prior slope and bounds, with ``rot0 = Bp X_0``), and the model's inlier and valid
    counts: ``[(gate, n_inliers, n_valid)]``.  Steps ``model``."""
    r = model.step(v, valid)
    rows, gates, hist = r.rows, [], None
    for j in range(model.H):
        fl = bool(model.floor[j])
        if j == 0 or fl != bool(model.floor[j - 1]):      # frame start, the horizon
            hist = [model.NOISE_SEED, model.NOISE_SEED]
        P, Bp = int(rows["prior"][j]), int(rows["prior_slope"][j])
        Dp = max(P, 0) + model.SIG
        lo = max(model.GATE_LO * Dp, model.GATE_N * hist[0])
        hi = model.GATE_HI * Dp
        lo, hi = (-lo, hi) if fl else (-hi, lo)
        gates.append(({"p": P, "bp": Bp, "lo": lo, "hi": hi, "rot0": Bp * X0},
                      int(rows["n_inliers"][j]), int(rows["n_valid"][j])))
        hist = [hist[1], int(rows["noise"][j])]
    return gates


def rtl_row_gate(rows, gates, stall, seed, sums_ready=True):
    """``(pix, sums, overflow)``: the block's stored pixels (``{"v", "ok", "sof",
    "eol"}``), row sums and overflow flag for ``rows`` ``[(v, ok)]`` (one frame) and one
    gate per row, the pixels and the gates offered with gaps, ``pix`` held back."""
    dut = RowGate(WIDTHS, X0)
    pixels = [{"data": {"v": int(v[i]), "valid": int(ok[i])}, "sof": int(j == 0 and i == 0),
               "eol": int(i == len(v) - 1)} for j, (v, ok) in enumerate(rows)
              for i in range(len(v))]
    params = [{k: g[k] for k in ("p", "bp", "lo", "hi", "rot0")} for g in gates]
    out = {"sums": []}

    async def pixel_source(ctx):
        await stream_source(ctx, dut.i, pixels, np.random.default_rng([seed, 1]), stall)

    async def gate_source(ctx):
        await stream_source(ctx, dut.params, params, np.random.default_rng([seed, 2]), stall)

    async def sums_sink(ctx):
        ctx.set(dut.sums.ready, int(sums_ready))
        async for _, _, valid, payload in ctx.tick().sample(dut.sums.valid, dut.sums.payload):
            if valid:
                out["sums"].append(to_python(payload))

    async def pix_sink(ctx):
        out["pix"] = await stream_sink(ctx, dut.pix, len(pixels),
                                       np.random.default_rng([seed, 3]), stall,
                                       timeout=20 * len(pixels) + 100)
        for _ in range(10):
            await ctx.tick()
        out["overflow"] = ctx.get(dut.overflow)

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(pixel_source, background=True)
    sim.add_testbench(gate_source, background=True)
    sim.add_testbench(sums_sink, background=True)
    sim.add_testbench(pix_sink)
    sim.run()
    return out["pix"], out["sums"], out["overflow"]


def stress_frame(seed):
    """A ground plane with rotation, noise, an obstacle, invalid pixels and rows the
    gate rejects, out-of-range values (saturated to s12)."""
    rng = np.random.default_rng(seed)
    g, rot = CAMERA.ground_flow(W, H, speed=0.09, yaw=0.004)
    v = g + rot + rng.normal(0, 0.03, (H, W))
    v[H // 2:H // 2 + 5, W // 3:W // 3 + 4] += 0.6
    v[1:6, 12:22] -= 0.4
    v[18:20] += rng.normal(0, 1.0, (2, W))
    valid = rng.random((H, W)) > 0.1
    valid[:, :2] = valid[:, -2:] = False
    V = quantise_flow(v)
    V[20, :5], V[21, :5] = 3000, -3000
    return V.astype(np.int64), valid


def random_gates(rows, seed):
    """Random gates over the ranges; every other row's bounds exactly on two of its
    pixels' ``16 e`` (both ends inclusive)."""
    rng = np.random.default_rng(seed)
    gates = []
    for j, (v, _) in enumerate(rows):
        p, bp = int(rng.integers(-700, 700)), int(rng.integers(-(1 << 19), 1 << 19))
        lo = -int(rng.integers(0, 6000))
        hi = lo + int(rng.integers(0, 12000))
        if j % 2:
            X = X0 + 2 * np.arange(len(v), dtype=np.int64)
            e16 = 16 * (saturate(np.asarray(v, np.int64), 12) - p - round_shift(bp * X, 13))
            lo, hi = sorted(int(x) for x in rng.choice(e16, 2))
        gates.append({"p": p, "bp": bp, "lo": lo, "hi": hi, "rot0": bp * X0})
    return gates


def check(rows, gates, stall, seed):
    pix, sums, overflow = rtl_row_gate(rows, gates, stall, seed)
    want_pix, want_sums = [], []
    for j, ((v, ok), g) in enumerate(zip(rows, gates)):
        p, s = gate_reference(v, ok, g)
        want_pix += [{**q, "sof": int(j == 0 and i == 0), "eol": int(i == len(v) - 1)}
                     for i, q in enumerate(p)]
        want_sums.append(s)
    assert pix == want_pix
    assert sums == want_sums
    assert overflow == 0
    return sums


@pytest.mark.parametrize("stall", [0.0, 0.3])
def test_row_gate_matches_integer_model_on_a_stress_frame(stall):
    """The model's own gates on its second frame (priors from the first): the same
    inliers as the model, row by row."""
    model = IntegerObstacleModel(CAMERA, W, H, PARAMS)
    first = stress_frame(1)
    golden_gates(model, *first)
    v, valid = stress_frame(2)
    gates = golden_gates(model, v, valid)
    rows = [(v[j], valid[j]) for j in range(H)]
    sums = check(rows, [g for g, _, _ in gates], stall, seed=5)
    assert [s["n"] for s in sums] == [n for _, n, _ in gates]
    assert [s["na"] for s in sums] == [na for _, _, na in gates]
    n = [s["n"] for s in sums]
    assert any(0 < a < b for a, b in zip(n, [s["na"] for s in sums]))   # pixels rejected


@pytest.mark.parametrize("stall,seed", [(0.0, 1), (0.3, 2), (0.6, 3)])
def test_row_gate_matches_reference_on_random_gates(stall, seed):
    """Random priors, slopes and bounds over their ranges, rows of every length."""
    rng = np.random.default_rng(seed)
    rows = []
    for length in (W, 1, 2, 17, W, 5, W, 9):
        v = rng.integers(-4000, 4000, length)
        v[rng.random(length) < 0.5] //= 8                    # and values inside s12
        rows.append((v, rng.random(length) > 0.2))
    check(rows, random_gates(rows, seed), stall, seed)


def test_overflow_when_sums_are_not_taken():
    rows = [(np.arange(4), np.ones(4, bool))] * 2
    gates = random_gates(rows, 1)
    assert rtl_row_gate(rows, gates, 0.0, 1, sums_ready=False)[2] == 1
