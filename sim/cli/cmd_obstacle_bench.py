"""``ridgeflow obstacle-bench``: the obstacle detector on the scene families' seed sets, as JSON.

The command parses and prints; the work is :mod:`ridgeflow.sim.obstacle_bench`.
"""

from __future__ import annotations

import json

from ridgeflow.golden.obstacle.families import FAMILIES, SEED_SETS, seed_set
from ridgeflow.sim import obstacle_bench as bench_module
from ridgeflow.sim.bench import machine
from ridgeflow.sim.cli.options import add_command, check_range
from ridgeflow.sim.obstacle_bench import GROUNDS, obstacle_benchmark, parse_ceiling

__all__ = ["add_parser"]


def add_parser(sub):
    p = add_command(sub, "obstacle-bench", __doc__,
                    "obstacle detection on the scene families' seed sets (JSON)",
                    bench_module.__doc__)
    p.add_argument("--seed-set", default="held-out", choices=tuple(SEED_SETS),
                   help="which seeds (default held-out)")
    p.add_argument("--seeds", default=None, metavar="N,N,...",
                   help="only these seeds of the set")
    p.add_argument("--family", action="append", default=None, choices=tuple(FAMILIES),
                   help="only these families (repeatable; default all)")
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
    p.add_argument("--cache", default=None,
                   help="rendered scenes and flow fields (default "
                        "$RIDGEFLOW_CACHE_DIR/obstacle-bench, else build/obstacle-bench)")
    p.add_argument("--size", default="320x240", metavar="WxH",
                   help="frame size of the drawn scenes (default 320x240)")
    p.add_argument("--frames", type=int, default=None,
                   help="frames per scene (default: the family's, 22: 16 flow fields)")
    p.add_argument("--supersample", type=int, default=None,
                   help="sub-samples per pixel (default: the family's, 2)")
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
    seeds = None
    if args.seeds is not None:
        try:
            seeds = [int(s) for s in args.seeds.split(",")]
        except ValueError:
            raise InputError(f"--seeds expects integers separated by commas, not "
                             f"{args.seeds!r}") from None
        allowed = seed_set(args.seed_set)
        bad = [s for s in seeds if s not in allowed]
        if bad:
            raise InputError(f"seed {bad[0]} is not in the {args.seed_set} set "
                             f"({allowed[0]}..{allowed[-1]})")
    check_range("--frames", args.frames, 1)
    check_range("--supersample", args.supersample, 1, 8)
    w, sep, h = args.size.lower().partition("x")
    if not sep or not w.isdigit() or not h.isdigit() or int(w) < 16 or int(h) < 16:
        raise InputError(f"--size expects WxH (each at least 16), not {args.size!r}")
    r = obstacle_benchmark(args.seed_set, args.family, args.config or ("paper", "improved"),
                           args.flow, args.cache, args.param or (), args.obstacle_model or "fixed",
                           seeds, args.quiet, args.old_design, (int(w), int(h)), args.frames,
                           args.supersample,
                           parse_ceiling(args.ceiling) if args.ceiling is not None else (),
                           args.ground)
    if args.brief:
        for c in r["configs"].values():
            c.pop("per_scene")
    print(json.dumps({"machine": machine(), **r}))
