"""RowSolver against the integer model's per-row values, in a loop with its neighbours'
references, with gaps on its inputs and back-pressure on its outputs.

The solver's neighbours are played by the bench with the integer model's gate and
threshold of one row (the references of ``test_row_gate.py`` and ``test_threshold.py``,
:func:`gate_sums` and :func:`threshold_noise` here): each gate the solver sends makes that row's sums, each row result it
sends makes that row's residual noise sums, in the order and at the earliest the
pipeline can give them.  What the solver sends is compared with the integer model's own
values (:class:`ridgeflow.golden.obstacle.model.IntegerObstacleModel`'s ``rows``): the
gate of every row (prior ``P``, prior slope ``Bp``, the bounds from its noise), every
row's results (mode, enable, offset, normaliser, slope ``beta``) and each frame's ``rho``
and ``K``, on frames that take every branch of the model (trusted, untrusted and
re-acquired rows, rows without floor, measured noise, capped offsets, rows without
parallax and inconsistent with the ground model).
"""

import numpy as np
import pytest
from amaranth.sim import Simulator

from ridgeflow.golden.fixedpoint import round_shift, saturate
from ridgeflow.golden.obstacle.model import Camera, IntegerObstacleModel, ObstacleParams, quantise_flow
from ridgeflow.hdl.obstacle.pipeline import obstacle_constants, obstacle_widths
from ridgeflow.hdl.obstacle.solver import MODE_FLOOR, MODE_NO_FLOOR, RowSolver
from ridgeflow.sim.harness.pysim_stream import to_python

CAMERA = Camera(focal_px=40.0, cx=15.5, cy=11.5, height_m=1.0, pitch_deg=10.0)
W, H = 32, 24
PARAMS = ObstacleParams(prefilter_taps=(1,))


def gate_sums(v, ok, gate, x0):
    """The integer model's gate on one row: its sums (``row_sums_layout``)."""
    V = saturate(np.asarray(v, np.int64), 12)
    X = x0 + 2 * np.arange(len(V), dtype=np.int64)
    e = V - gate["p"] - round_shift(gate["bp"] * X, 13)
    inl = ok & (16 * e >= gate["lo"]) & (16 * e <= gate["hi"])
    return {"n": int(inl.sum()), "sx": int(X[inl].sum()), "sxx": int((X[inl] ** 2).sum()),
            "sv": int(V[inl].sum()), "sxv": int((X[inl] * V[inl]).sum()),
            "na": int(ok.sum()), "sxa": int(X[ok].sum()), "sva": int(V[ok].sum()),
            "p": gate["p"]}


def threshold_noise(v, ok, res, x0):
    """The integer model's residual noise sums of one row (``sky_fit``) for its results."""
    V = saturate(np.asarray(v, np.int64), 12)
    X = x0 + 2 * np.arange(len(V), dtype=np.int64)
    r = V - res["off"] - round_shift((res["step"] // 2) * X, 13)
    below = -r if res["mode"] == MODE_FLOOR else r
    return {"a": int(np.maximum(below[ok], 0).sum()), "n": int(ok.sum())}


def row_solver_reference(model, fields):
    """Per frame, the integer model's ``(gates, results, (rho, K))``: the gate of each
    row (``gate_params_layout``), the results of each row (``row_results_layout``) and
    the frame's estimates (None while unknown)."""
    x0, out = -model.C2, []
    for v, valid in fields:
        rows = model.step(v, valid).rows
        gates, results, hist = [], [], None
        for j in range(model.H):
            fl = bool(model.floor[j])
            if j == 0 or fl != bool(model.floor[j - 1]):      # frame start, the horizon
                hist = [model.NOISE_SEED, model.NOISE_SEED]
            P, Bp = int(rows["prior"][j]), int(rows["prior_slope"][j])
            Dp = max(P, 0) + model.SIG
            lo = max(model.GATE_LO * Dp, model.GATE_N * hist[0])
            hi = model.GATE_HI * Dp
            lo, hi = (-lo, hi) if fl else (-hi, lo)
            gates.append({"p": P, "bp": Bp, "lo": lo, "hi": hi, "rot0": Bp * x0})
            hist = [hist[1], int(rows["noise"][j])]
            beta = int(rows["slope"][j])
            results.append({"mode": MODE_FLOOR if fl else MODE_NO_FLOOR,
                            "en": int(bool(rows["enabled"][j])), "off": int(rows["offset"][j]),
                            "d": int(rows["norm"][j]), "rot0": beta * x0, "step": 2 * beta})
        out.append((gates, results, (model.R_prev, model.K)))
    return out


def rtl_row_solver(fields, stall, seed, params=PARAMS):
    """Per frame, the solver's ``(gates, results, (rho, K))`` (as
    :func:`row_solver_reference`), its neighbours played by :func:`gate_sums` and
    :func:`threshold_noise`."""
    model = IntegerObstacleModel(CAMERA, W, H, params)
    widths, consts = obstacle_widths(model), obstacle_constants(model)
    x0 = consts["X0"]
    dut = RowSolver(widths, consts)
    rows = [(v[j], ok[j]) for v, ok in fields for j in range(H)]
    n = len(rows)
    got = {"gates": [], "results": [], "estimates": []}
    made = {"sums": [], "rnoise": []}       # what the neighbours have made so far

    async def bench(ctx):
        # One coroutine for every stream (a clock costs one tick of the bench).
        rng = np.random.default_rng(seed)
        inputs = {"sums": dut.sums, "rnoise": dut.rnoise}
        showing, sent = dict.fromkeys(inputs), dict.fromkeys(inputs, 0)
        cycles = 0
        while len(got["estimates"]) < len(fields):
            cycles += 1
            assert cycles < 2000 * n, f"{len(got['estimates'])} frames done in {cycles} clocks"
            ready = {"params": rng.random() >= stall, "results": rng.random() >= stall}
            ctx.set(dut.params.ready, int(ready["params"]))
            ctx.set(dut.results.ready, int(ready["results"]))
            for name, stream in inputs.items():      # offer the next item, with gaps
                if showing[name] is None and sent[name] < len(made[name]) \
                        and rng.random() >= stall:
                    showing[name] = made[name][sent[name]]
                    ctx.set(stream.payload, showing[name])
                    ctx.set(stream.valid, 1)
            (_, _, p_valid, p_payload, r_valid, r_payload, s_ready, n_ready, pulse, rho, rk,
             k, kk) = await ctx.tick().sample(
                dut.params.valid, dut.params.payload, dut.results.valid, dut.results.payload,
                dut.sums.ready, dut.rnoise.ready, dut.estimate, dut.rho, dut.rho_known,
                dut.speed_k, dut.speed_known)
            if p_valid and ready["params"]:          # the gate makes the row's sums
                got["gates"].append(to_python(p_payload))
                j = len(got["gates"]) - 1
                made["sums"].append(gate_sums(*rows[j], got["gates"][j], x0))
            if r_valid and ready["results"]:         # the threshold, its noise sums
                got["results"].append(to_python(r_payload))
                j = len(got["results"]) - 1
                made["rnoise"].append({**threshold_noise(*rows[j], got["results"][j], x0),
                                       "first": int(j % H == 0)})
            for name, taken in (("sums", s_ready), ("rnoise", n_ready)):
                if showing[name] is not None and taken:
                    showing[name] = None
                    sent[name] += 1
                    ctx.set(inputs[name].valid, 0)
            if pulse:
                got["estimates"].append((rho if rk else None, k if kk else None))

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    return [(got["gates"][f * H:(f + 1) * H], got["results"][f * H:(f + 1) * H],
             got["estimates"][f]) for f in range(len(fields))]


def stress_fields(frames, seed=1):
    """Flow fields that take every branch of the model's rows (as the pipeline test's):
    ground plane with rotation, an obstacle, noise, invalid pixels and rows without
    enough of them, out-of-range values, sky motion and an obstacle rising above the
    horizon, floor rows slower than the last frame's ground model and rows three times
    faster (their offsets capped)."""
    rng = np.random.default_rng(seed)
    out = []
    for t in range(frames):
        g, rot = CAMERA.ground_flow(W, H, speed=0.08 + 0.01 * t, yaw=0.004 * (-1) ** t)
        v = g + rot + rng.normal(0, 0.03, (H, W))
        v[H // 2:H // 2 + 5, W // 3:W // 3 + 4] += 0.6
        v[2:5, 4:8] += 0.5 * (t % 2)
        v[1:6, 12:22] -= 0.4
        if t == 2:
            v[H - 4:] *= 0.5
        valid = rng.random((H, W)) > 0.05
        valid[:, :2] = valid[:, -2:] = False
        if t == 1:
            valid[13:16, 5:] = False
            valid[17, 3:W // 5] = False
            v[18:20] += rng.normal(0, 1.0, (2, W))
            v[H - 2:] += 2 * g[H - 2:]
        V = quantise_flow(v)
        if t == 2:
            V[20, :5], V[21, :5] = 3000, -3000
        out.append((V.astype(np.int64), valid))
    return out


def branches(model, fields):
    """Which of the model's row branches the frames take."""
    taken = dict.fromkeys(("trusted", "untrusted", "reacquired", "no_floor", "capped",
                           "disabled", "enabled", "noise_measured"), False)
    for v, valid in fields:
        rows = model.step(v, valid).rows
        fl = model.floor
        taken["trusted"] |= bool(rows["trusted"][fl].any())
        taken["untrusted"] |= bool((~rows["trusted"][fl]).any())
        taken["reacquired"] |= bool(rows["reacquired"].any())
        taken["no_floor"] |= bool((~fl).any())
        taken["capped"] |= bool(rows["capped"].any())
        taken["disabled"] |= bool((~rows["enabled"][fl]).any())
        taken["enabled"] |= bool(rows["enabled"][fl].any())
        taken["noise_measured"] |= bool((rows["noise"] != model.NOISE_SEED).any())
    return taken


FIELDS = stress_fields(3)


def test_stress_fields_take_every_branch():
    taken = branches(IntegerObstacleModel(CAMERA, W, H, PARAMS), FIELDS)
    assert all(taken.values()), taken


@pytest.mark.parametrize("stall,seed", [(0.0, 1), (0.5, 2)])
def test_row_solver_matches_integer_model(stall, seed):
    ref = row_solver_reference(IntegerObstacleModel(CAMERA, W, H, PARAMS), FIELDS)
    got = rtl_row_solver(FIELDS, stall, seed)
    for f, ((g_gates, g_res, g_est), (r_gates, r_res, r_est)) in enumerate(zip(got, ref)):
        for j in range(H):
            assert g_gates[j] == r_gates[j], (f, j, "gate")
            assert g_res[j] == r_res[j], (f, j, "results")
        assert g_est == r_est, (f, "estimates")
    assert ref[0][2][0] is not None and ref[-1][2][1] is not None   # rho and K known
