"""``ridgeflow obstacle-bench``: the obstacle detector on the scene families' seed sets, as JSON.

The command parses and prints; the work is :mod:`ridgeflow.sim.obstacle_bench`.
"""

from __future__ import annotations

import json

from ridgeflow.sim import obstacle_bench as bench_module
from ridgeflow.sim.bench import machine
from ridgeflow.sim.cli.options import (add_command, add_scene_set_arguments, check_range,
                                         scene_set_options)
from ridgeflow.sim.obstacle_bench import GROUNDS, obstacle_benchmark, parse_ceiling

__all__ = ["add_parser"]


def add_parser(sub):
    p = add_command(sub, "obstacle-bench", __doc__,
                    "obstacle detection on the scene families' seed sets (JSON)",
                    bench_module.__doc__)
    add_scene_set_arguments(p, "held-out", "22: 16 flow fields")
    p.add_argument("--config", action="append", default=None,
                   help="flow core configuration (repeatable; default paper and improved)")
    p.add_argument("--flow", choices=("estimated", "gt"), default="estimated",
                   help="the flow core's fixed-point flow (default) or the exact flow")
    p.add_argument("--obstacle-model", choices=("fixed", "float"), default=None,
                   help="integer (default) or float obstacle model")
    p.add_argument("--ground", choices=GROUNDS, default="detector",
                   help="the detector's own ground model (default), or, as a diagnostic, "
                        "one fitted to the pixels the ground truth says are not obstacle "
                        "(golden/obstacle/oracle_ground.py): how much recall the detector's "
                        "ground model loses")
    p.add_argument("--param", action="append", default=None, metavar="NAME=VALUE",
                   help="override an ObstacleParams field (repeatable)")
    p.add_argument("--old-design", action="store_true",
                   help="start from the constant-threshold detector (ObstacleParams.old_design)")
    p.add_argument("--ceiling", default=None, metavar="RATIO,RATIO,...",
                   help="also score the candidates before smoothing at these thresholds of "
                        "the normalised residual (the design's is 0.5): what the flow gives "
                        "the detector")
    p.add_argument("--brief", action="store_true", help="leave out the per-scene scores")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_obstacle_bench)


def run_obstacle_bench(args):
    from ridgeflow.sim.errors import InputError
    if args.ground == "oracle" and args.obstacle_model is not None:
        raise InputError("--ground oracle runs its own float decision: it takes no "
                         "--obstacle-model")
    seeds, size = scene_set_options(args)
    check_range("--frames", args.frames, 1)
    r = obstacle_benchmark(args.seed_set, args.family, args.config or ("paper", "improved"),
                           args.flow, args.cache, args.param or (), args.obstacle_model or "fixed",
                           seeds, args.quiet, args.old_design, size, args.frames,
                           args.supersample,
                           parse_ceiling(args.ceiling) if args.ceiling is not None else (),
                           args.ground)
    if args.brief:
        for c in r["configs"].values():
            c.pop("per_scene")
    print(json.dumps({"machine": machine(), **r}))
