"""Benchmarks that print figures, never timed tests (``ridgeflow bench``).

``ridgeflow bench golden`` times the golden models in frames per second at
316x252 and 640x480: one frame = one new derivative set and one flow field,
as in a running sequence.

``ridgeflow bench sim`` runs one stage on the same frames in Amaranth's
simulator and in Verilator, side by side, and prints both simulated cycles
per second, their ratio and the Verilator build time.
"""

from __future__ import annotations

import platform
import time

import numpy as np

from ridgeflow.golden.flow.model import FlowModel

from ridgeflow.sim.flow_source import config_or_error

__all__ = ["machine", "synthetic_sequence", "bench_golden", "bench_sim"]


def machine() -> str:
    import os
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} {platform.python_version()}"


def synthetic_sequence(w, h, n, seed=0):
    """Textured frames translating by (0.7, -0.4) px per frame."""
    import cv2
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (h + 40, w + 40)), (0, 0), 1.5)
    base = (base - base.min()) / np.ptp(base) * 220 + 15
    out = []
    for k in range(n):
        M = np.float32([[1, 0, 0.7 * k - 20], [0, 1, -0.4 * k - 20]])
        out.append(np.clip(cv2.warpAffine(base, M, (w, h)), 0, 255).astype(np.uint8))
    return out


def bench_golden(config="paper", frames=5, sizes=((316, 252), (640, 480))) -> list[dict]:
    cfg = config_or_error(config)
    rows = []
    for w, h in sizes:
        for model in ("fixed", "float"):
            seq = synthetic_sequence(w, h, cfg.frames_needed - 1 + frames)
            it = FlowModel(cfg, model).run(seq)
            next(it)                      # start-up: fill the window
            t0 = time.perf_counter()
            n = sum(1 for _ in it)
            dt = time.perf_counter() - t0
            rows.append({"model": model, "config": cfg.name, "width": w, "height": h,
                         "frames": n, "seconds_per_frame": dt / n, "fps": n / dt})
    return rows


def bench_sim(stage="flow", config="paper", crop="64x48", frames=7) -> dict:
    from ridgeflow.hdl.flow.stage_tops import build_stage
    from ridgeflow.sim.sequences import crop_frames, parse_crop
    from ridgeflow.sim.sequences import load_frames
    from ridgeflow.sim.harness.expected import stage_input_frames
    from ridgeflow.sim.harness.verilator_backend import bench_cycles_per_s
    from ridgeflow.sim.toolchain.designs import require_hardware
    cfg = config_or_error(config)
    require_hardware(cfg, stage)
    seq, _ = load_frames("yosemite", 4, 4 + frames)
    seq = crop_frames(seq, parse_crop(crop))
    inputs, _ = stage_input_frames(stage, seq, cfg)
    h, w = inputs[0].shape
    top = build_stage(stage, cfg, w, h)
    r = bench_cycles_per_s(top, inputs, name=f"bench_{stage}_{cfg.name}_{w}x{h}")
    r.update(stage=stage, config=cfg.name, width=w, height=h, frames=len(inputs))
    return r
