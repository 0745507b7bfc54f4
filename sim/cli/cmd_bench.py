"""``ridgeflow bench``: benchmarks that print figures (never timed tests).

The command parses and prints; the work is :mod:`ridgeflow.sim.bench`.
"""

from __future__ import annotations

import json

from ridgeflow.sim.bench import machine, bench_golden, bench_sim
from ridgeflow.sim.cli.options import add_command, check_range
from ridgeflow.sim.errors import InputError
from ridgeflow.sim.flow_source import config_or_error
from ridgeflow.sim.sequences import parse_crop
from ridgeflow.sim import bench

__all__ = ["add_parser"]


def add_parser(sub):
    p = add_command(sub, "bench", __doc__, "benchmarks (print figures)", bench.__doc__)
    p.add_argument("what", choices=["golden", "sim"], help="which benchmark")
    p.add_argument("--config", default="paper",
                   help="algorithm configuration (default paper)")
    p.add_argument("--stage", default="flow", help="sim: stage to simulate (default flow)")
    p.add_argument("--crop", default="64x48", help="sim: frame size, a crop of Yosemite "
                                                   "(default 64x48)")
    p.add_argument("--frames", type=int, default=5, help="timed frames per size (default 5)")
    p.add_argument("--sizes", default="316x252,640x480", help="WxH list")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_bench)


def _sizes(text):
    """The ``--sizes`` list ``WxH,WxH,...`` as ``[(w, h), ...]``."""
    sizes = []
    for s in text.split(","):
        w, sep, h = s.strip().lower().partition("x")
        if not sep or not w.isdigit() or not h.isdigit() or int(w) < 1 or int(h) < 1:
            raise InputError(f"--sizes expects WxH,WxH,... (positive integers), not {text!r}")
        sizes.append((int(w), int(h)))
    return sizes


def run_bench(args):
    config_or_error(args.config)
    check_range("--frames", args.frames, 1)
    if args.what == "sim":
        from ridgeflow.hdl.flow.stage_tops import STAGES
        if args.stage not in STAGES:
            raise InputError(f"unknown stage {args.stage!r} (known: {', '.join(STAGES)})")
        parse_crop(args.crop)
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
    rows = bench_golden(args.config, args.frames, _sizes(args.sizes))
    if args.json:
        print(json.dumps({"machine": machine(), "results": rows}))
        return
    print(f"golden models, config {args.config}, on {machine()}")
    for r in rows:
        print(f"  {r['model']:5s} {r['width']}x{r['height']}: {r['fps']:7.2f} frames/s "
              f"({1000 * r['seconds_per_frame']:.0f} ms per frame)")
