"""Run a stage top on frames with a backend and compare with the golden model.

This is the backend-independent half of ``ridgeflow sim``: it builds the
stage (:func:`hdl.stage_tops.build_stage`), turns frames into the stage's
input words, runs a backend (``pysim`` or ``verilator``, both with the timing
model of :mod:`sim.pysim_backend`), and compares every output frame whose
window is full with the integer golden model, word for word.
"""

from __future__ import annotations

import time

import numpy as np

from golden.model import FlowModel
from golden.stages import derivative_set
from golden.arith import IntegerArithmetic
from hdl.stage_tops import build_stage, output_centre_offset, startup_frames

from .payload_codec import pack, unpack
from .stall import StallPattern

__all__ = ["stage_input_frames", "expected_frames", "run_stage", "compare_frames",
           "decode_flow", "expected_frames_from_sidecar"]


def _derivative_words(d):
    from hdl.derivatives import derivative_layout
    return pack({"gx": d[..., 0], "gy": d[..., 1], "gt": d[..., 2]}, derivative_layout())


def golden_derivatives(frames, cfg):
    """D of each frame that has a full window: {frame index: (H, W, 3)}."""
    nd = len(cfg.derivative_taps)
    r = nd // 2
    return {j: derivative_set(frames[j - r:j + r + 1], cfg, IntegerArithmetic(cfg))
            for j in range(r, len(frames) - r)}


def numpy_store(words, depth, width):
    """The frame store's lockstep stream, modelled with numpy arrays.

    Word frame ``n`` holds, per pixel, frames ``n - depth .. n`` (oldest in the
    lowest bits), positions never written as 0: what
    :class:`hdl.frame_store.OnChipFrameStore` (or an external memory) feeds.
    """
    wide = (depth + 1) * width > 64          # Python integers beyond 64 bits
    out = []
    for n, cur in enumerate(words):
        dtype = object if wide else np.uint64
        acc = np.zeros(cur.shape, dtype)
        for k in range(depth + 1):
            src = n - depth + k
            if src >= 0:
                w = words[src].astype(dtype)
                acc |= (w << (k * width)) if wide else (w << np.uint64(k * width))
        out.append(acc)
    return out


def stage_input_frames(stage, frames, cfg, store="onchip"):
    """(input word frames, index of the camera frame each belongs to)."""
    if stage in ("der", "flow"):
        words = [np.asarray(f, np.uint64) for f in frames]
        if store == "external":
            words = numpy_store(words, len(cfg.derivative_taps) - 1, 8)
        return words, list(range(len(frames)))
    ds = golden_derivatives(frames, cfg)
    idx = sorted(ds)
    words = [_derivative_words(ds[j]) for j in idx]
    if store == "external" and cfg.derivative_sets > 1:
        words = numpy_store(words, cfg.derivative_sets - 1, 24)
    return words, idx


def flow_words(stages, cfg):
    from hdl.flow_pipeline import flow_layout
    return pack({"u": stages.flow[..., 0], "v": stages.flow[..., 1],
                 "valid": stages.valid.astype(np.int64)}, flow_layout(cfg))


def expected_frames(stage, frames, cfg):
    """{output frame index: expected word frame} for the outputs with a full window."""
    inputs, belongs = stage_input_frames(stage, frames, cfg)
    n_out = len(inputs)
    skip = startup_frames(stage, cfg)
    off = output_centre_offset(stage, cfg)
    out = {}
    if stage == "der":
        ds = golden_derivatives(frames, cfg)
        for n in range(skip, n_out):
            out[n] = _derivative_words(ds[belongs[n] - off])
    elif stage == "ofc":
        ds = golden_derivatives(frames, cfg)
        model = FlowModel(cfg)
        k = cfg.derivative_sets
        for n in range(skip, n_out):
            sets = [ds[belongs[n] - k + 1 + q] for q in range(k)]
            out[n] = flow_words(model.flow_from_derivatives(sets), cfg)
    else:
        for centre, st in FlowModel(cfg).run(frames):
            out[centre + off] = flow_words(st, cfg)
    return out


def decode_flow(words, cfg):
    """(flow px (H, W, 2) float32, valid (H, W) bool) from flow words."""
    from hdl.flow_pipeline import flow_layout
    f = unpack(words, flow_layout(cfg))
    scale = float(1 << cfg.output_frac_bits)
    flow = np.stack([f["u"], f["v"]], -1).astype(np.float32) / scale
    return flow, f["valid"].astype(bool)


def compare_frames(got: dict, expected: dict, limit=10):
    """Mismatch count and the first few mismatches, by frame, row and column."""
    total, first = 0, []
    for n, exp in sorted(expected.items()):
        g = got.get(n)
        if g is None or g.shape != exp.shape:
            total += exp.size
            first.append({"frame": n, "error": "missing or wrong size",
                          "shape": None if g is None else list(g.shape)})
            continue
        bad = np.argwhere(g != exp)
        total += len(bad)
        for y, x in bad[:max(0, limit - len(first))]:
            first.append({"frame": n, "row": int(y), "col": int(x),
                          "got": int(g[y, x]), "expected": int(exp[y, x])})
    return total, first[:limit]


def run_stage(stage, frames, cfg, backend="pysim", stall=0.0, seed=0, vblank=10,
              vcd=None, sidecar=None, progress=None, max_size=None, store="onchip",
              **backend_options):
    """Simulate ``stage`` on ``frames`` (uint8 arrays); returns (result dict, outputs).

    ``store="external"`` (der, ofc) simulates the core without its frame store,
    fed by :func:`numpy_store`.
    """
    inputs, _ = stage_input_frames(stage, frames, cfg, store)
    h = max(f.shape[0] for f in inputs)
    w = max(f.shape[1] for f in inputs)
    mw, mh = max_size or (w, h)
    top = build_stage(stage, cfg, mw, mh, store)
    pattern = StallPattern(stall, stall, seed)
    if backend not in ("pysim", "verilator"):
        raise ValueError(f"unknown backend {backend!r} (known: pysim, verilator)")
    if backend == "pysim":
        backend_options["progress"] = progress
    else:
        backend_options["name"] = f"ridgeflow_{stage}_{cfg.name}_{store}"
    t0 = time.perf_counter()
    if vcd is not None:
        from .vcd_compare import run_with_vcd
        params = {"stage": stage, "config": cfg.name, "store": store, "stall": stall,
                  "seed": seed, "vblank": vblank, **(sidecar or {})}
        outs, stats = run_with_vcd(backend, top, inputs, pattern, vcd, params=params,
                                   vblank=vblank, **backend_options)
    elif backend == "pysim":
        from .pysim_backend import run_frames
        outs, stats = run_frames(top, inputs, pattern, vblank=vblank, **backend_options)
    else:
        from .verilator_backend import run_frames
        outs, stats = run_frames(top, inputs, pattern, vblank=vblank, **backend_options)
    wall = time.perf_counter() - t0
    got = dict(enumerate(outs))
    exp = expected_frames(stage, frames, cfg)
    mismatches, first = compare_frames(got, exp)
    if len(outs) != len(inputs):
        mismatches += 1
        first.insert(0, {"error": f"{len(outs)} output frames for {len(inputs)} input frames"})
    span = stats["last_in"] - stats["first_in"] + 1 - stats["blank_cycles"]
    result = {
        "stage": stage, "backend": backend, "config": cfg.name, "store": store,
        "input_frames": len(inputs), "frames": len(exp),
        "width": int(inputs[0].shape[1]), "height": int(inputs[0].shape[0]),
        "pixels": stats["pixels"], "cycles": stats["cycles"],
        "pixels_per_clock": stats["pixels"] / span if span > 0 else 0.0,
        "input_stall_cycles": stats["input_stall_cycles"],
        "mismatches": int(mismatches), "first_mismatches": first,
        "latency_clocks": stats["first_out"] - stats["first_in"],
        "latency_lines": round((stats["first_out"] - stats["first_in"]) / inputs[0].shape[1], 2),
        "stall": stall, "seed": seed, "vblank": vblank,
        "sim_cycles_per_s": stats.get("sim_cycles_per_s", stats["cycles"] / max(wall, 1e-9)),
        "build_seconds": stats.get("build_seconds"),
        "wall_seconds": round(wall, 3),
    }
    return result, got


def expected_frames_from_sidecar(sidecar: dict, input_dir):
    """Golden output frames of a recorded run, from its sidecar and its input frames."""
    from golden.config import get_config
    from .sequences import load_frames
    from .cmd_sim import crop_frames
    cfg = get_config(sidecar["config"])
    frames, _ = load_frames(str(input_dir))
    a, b = sidecar.get("frames_slice", [None, None])
    frames = crop_frames(frames[a:b], sidecar.get("crop"))
    return expected_frames(sidecar["stage"], frames, cfg)
