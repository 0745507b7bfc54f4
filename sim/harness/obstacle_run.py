"""Run the obstacle pipeline's hardware (either simulator) and check it against the integer model.

:func:`run_obstacles_hdl` streams flow fields (``v`` in s4.8 integers and
``valid``) through :class:`ridgeflow.hdl.obstacle.top.ObstacleTop` and compares every
output mask, and every frame's ``rho`` and ``K``, with
:class:`ridgeflow.golden.obstacle.model.IntegerObstacleModel`, bit for bit.  Input word:
``v`` in bits 15:0 (two's complement), ``valid`` in bit 16.
"""

from __future__ import annotations

import time

import numpy as np

from ridgeflow.golden.obstacle.model import IntegerObstacleModel, ObstacleParams

from ridgeflow.sim.harness.backends import check_backend, run_frames
from ridgeflow.sim.harness.stall import StallPattern

__all__ = ["input_words", "decode_outputs", "run_obstacles_hdl"]


def input_words(v, valid) -> np.ndarray:
    """Pixel words of one flow field for the obstacle top."""
    v = np.asarray(v, dtype=np.int64)
    return ((v & 0xFFFF) | (np.asarray(valid, bool).astype(np.int64) << 16)).astype(np.uint64)


def _signed(x, bits):
    x = int(x) & ((1 << bits) - 1)
    return x - (1 << bits) if x >> (bits - 1) else x


def decode_outputs(words, k_bits) -> dict:
    """``mask`` (H, W) bool, ``valid``, and the estimates carried by the frame's last pixel."""
    words = np.asarray(words, dtype=np.uint64)
    last = int(words.ravel()[-1])
    return {
        "mask": (words & 1).astype(bool), "valid": ((words >> 1) & 1).astype(bool),
        "rho": _signed(last >> 4, 24) if (last >> 2) & 1 else None,
        "speed_k": _signed(last >> 28, k_bits) if (last >> 3) & 1 else None,
    }


def run_obstacles_hdl(fields, camera, params: ObstacleParams | None = None, backend="pysim",
                      stall=0.0, seed=0, vblank=10, build_dir=None):
    """Simulate the obstacle pipeline on ``fields`` (a list of ``(v s4.8, valid)``).

    Returns ``(result, frames)``: ``result`` has ``mismatches`` (mask pixels
    plus estimates that differ from the integer model), ``first_mismatches``,
    ``pixels_per_clock``, ``input_stall_cycles``, ``cycles``, ``frames``,
    ``backend``, ``wall_seconds``; ``frames`` the decoded outputs
    (:func:`decode_outputs`), one per field.  ``build_dir``: the Verilator model cache
    (default ``$RIDGEFLOW_CACHE_DIR/verilator``, else ``build/verilator``).
    """
    from ridgeflow.hdl.obstacle.top import ObstacleTop

    fields = [(np.asarray(v), np.asarray(ok, bool)) for v, ok in fields]
    if not fields:
        raise ValueError("no flow fields to detect obstacles in")
    h, w = fields[0][0].shape
    for v, ok in fields:
        if v.shape != (h, w) or ok.shape != (h, w):
            raise ValueError(f"every flow field must be {w}x{h}, not {v.shape[1]}x{v.shape[0]}")
    top = ObstacleTop(camera, w, h, params)
    pattern = StallPattern(stall, stall, seed)
    inputs = [input_words(v, ok) for v, ok in fields]
    t0 = time.perf_counter()
    options = {} if backend == "pysim" else {"name": f"ridgeflow_obstacles_{w}x{h}",
                                             "build_dir": build_dir}
    outs, stats = run_frames(check_backend(backend), top, inputs, pattern, vblank=vblank,
                             timeout_factor=200, **options)
    wall = time.perf_counter() - t0
    got = [decode_outputs(o, top.k_bits) for o in outs]

    model = IntegerObstacleModel(camera, w, h, params)
    mismatches, first = 0, []
    if len(got) != len(fields):
        mismatches += 1
        first.append({"error": f"{len(got)} output frames for {len(fields)} input frames"})
    for n, ((v, ok), g) in enumerate(zip(fields, got)):
        exp = model.step(v, ok)
        bad = np.argwhere(g["mask"] != exp.mask)
        mismatches += len(bad)
        for y, x in bad[:max(0, 10 - len(first))]:
            first.append({"frame": n, "row": int(y), "col": int(x),
                          "got": int(g["mask"][y, x]), "expected": int(exp.mask[y, x])})
        for key in ("rho", "speed_k"):
            if g[key] != exp.raw[key]:
                mismatches += 1
                if len(first) < 10:
                    first.append({"frame": n, "estimate": key, "got": g[key],
                                  "expected": exp.raw[key]})
    span = stats["last_in"] - stats["first_in"] + 1 - stats["blank_cycles"]
    result = {
        "backend": backend, "frames": len(fields), "width": w, "height": h,
        "mismatches": int(mismatches), "first_mismatches": first,
        "pixels": stats["pixels"], "cycles": stats["cycles"],
        "pixels_per_clock": stats["pixels"] / span if span > 0 else 0.0,
        "input_stall_cycles": stats["input_stall_cycles"],
        "latency_clocks": stats["first_out"] - stats["first_in"],
        "stall": stall, "seed": seed, "vblank": vblank, "wall_seconds": round(wall, 3),
    }
    return result, got
