"""``ridgeflow bench``: benchmarks that print figures (never timed tests).

``ridgeflow bench golden`` times the golden models in frames per second at
316x252 and 640x480: one frame = one new derivative set and one flow field,
as in a running sequence.

``ridgeflow bench sim`` runs one stage on the same frames in Amaranth's
simulator and in Verilator, side by side, and prints both simulated cycles
per second, their ratio and the Verilator build time.
"""

from __future__ import annotations

import json
import platform
import time

import numpy as np

from golden.model import FlowModel

from .flow_source import config_or_error

__all__ = ["add_parser", "bench_golden"]


def add_parser(sub):
    p = sub.add_parser("bench", help="benchmarks (print figures)", description=__doc__)
    p.add_argument("what", choices=["golden", "sim"], help="which benchmark")
    p.add_argument("--config", default="paper")
    p.add_argument("--stage", default="flow", help="sim: stage to simulate (default flow)")
    p.add_argument("--crop", default="64x48", help="sim: frame size, a crop of Yosemite "
                                                   "(default 64x48)")
    p.add_argument("--frames", type=int, default=5, help="timed frames per size (default 5)")
    p.add_argument("--sizes", default="316x252,640x480", help="WxH list")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run_bench)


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
    from hdl.stage_tops import build_stage
    from .cmd_sim import crop_frames, parse_crop
    from .sequences import load_frames
    from .stage_run import stage_input_frames
    from .verilator_backend import bench_cycles_per_s
    cfg = config_or_error(config)
    seq, _ = load_frames("yosemite", 4, 4 + frames)
    seq = crop_frames(seq, parse_crop(crop))
    inputs, _ = stage_input_frames(stage, seq, cfg)
    h, w = inputs[0].shape
    top = build_stage(stage, cfg, w, h)
    r = bench_cycles_per_s(top, inputs, name=f"bench_{stage}_{cfg.name}_{w}x{h}")
    r.update(stage=stage, config=cfg.name, width=w, height=h, frames=len(inputs))
    return r


def run_bench(args):
    if args.what == "sim":
        r = bench_sim(args.stage, args.config, args.crop, args.frames if args.frames != 5 else 7)
        if args.json:
            print(json.dumps({"machine": machine(), **r}))
            return
        print(f"stage {r['stage']} ({r['config']}) on {r['frames']} frames of "
              f"{r['width']}x{r['height']}, {r['cycles']} cycles, on {machine()}")
        print(f"  pysim:     {r['pysim_cycles_per_s']:12.0f} cycles/s")
        print(f"  verilator: {r['verilator_cycles_per_s']:12.0f} cycles/s "
              f"({r['speedup']:.0f} x pysim), model build {r['verilator_build_seconds']:.0f} s")
        print(f"  outputs identical: {r['outputs_match']}, statistics identical: "
              f"{r['stats_match']}")
        return
    sizes = []
    for s in args.sizes.split(","):
        w, h = s.lower().split("x")
        sizes.append((int(w), int(h)))
    rows = bench_golden(args.config, args.frames, sizes)
    if args.json:
        print(json.dumps({"machine": machine(), "results": rows}))
        return
    print(f"golden models, config {args.config}, on {machine()}")
    for r in rows:
        print(f"  {r['model']:5s} {r['width']}x{r['height']}: {r['fps']:7.2f} frames/s "
              f"({1000 * r['seconds_per_frame']:.0f} ms per frame)")
