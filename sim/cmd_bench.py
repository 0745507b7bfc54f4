"""``ridgeflow bench``: benchmarks that print figures (never timed tests).

``ridgeflow bench golden`` times the golden models in frames per second at
316x252 and 640x480: one frame = one new derivative set and one flow field,
as in a running sequence.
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
    p.add_argument("what", choices=["golden"], help="which benchmark")
    p.add_argument("--config", default="paper")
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


def run_bench(args):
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
