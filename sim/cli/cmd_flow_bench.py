"""``ridgeflow flow-bench``: the flow core against the scene families' exact flow.

The command parses and prints; the work is :mod:`ridgeflow.sim.flow_bench`.
"""

from __future__ import annotations

import json

from ridgeflow.golden.flow.model import MODELS
from ridgeflow.sim import flow_bench as bench_module
from ridgeflow.sim.bench import machine
from ridgeflow.sim.cli.options import add_command, add_scene_set_arguments, scene_set_options
from ridgeflow.sim.errors import InputError
from ridgeflow.sim.flow_bench import DEFAULT_CONFIGS, flow_benchmark

__all__ = ["add_parser"]


def add_parser(sub):
    p = add_command(sub, "flow-bench", __doc__,
                    "flow accuracy on the scene families' exact flow (JSON or a table)",
                    bench_module.__doc__)
    add_scene_set_arguments(p, "tuning", 22)
    p.add_argument("--config", action="append", default=None,
                   help="flow core configuration, named or a sweep candidate (repeatable; "
                        "default " + ", ".join(DEFAULT_CONFIGS) + ")")
    p.add_argument("--model", choices=MODELS, default="fixed",
                   help="integer model (default) or float reference")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes over scenes (default: every core)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_flow_bench)


def _fmt(x, spec):
    """``x`` formatted with ``spec`` (``W.Pf``), or ``-`` in the same width for None."""
    return format(x, spec) if x is not None else "-".rjust(int(spec.split(".")[0]))


def run_flow_bench(args):
    seeds, size = scene_set_options(args)
    r = flow_benchmark(args.seed_set, args.family, args.config, args.model, args.cache,
                       seeds, args.jobs, args.quiet, size, args.frames,
                       args.supersample)
    if args.json:
        print(json.dumps({"machine": machine(), **r}))
        return
    print(f"flow-bench: {r['seed_set']} seeds, {r['model']} model, {r['size'][0]}x"
          f"{r['size'][1]}, border {r['border']}; errors in px/frame (AAE in degrees); "
          f"slow: floor pixels moving at most 1 px/frame")
    print(f"{'config':14s} {'family':10s} {'AAE':>6s} {'EPE':>6s} | {'floor v rms':>11s} "
          f"{'p95':>6s} | {'slow v rms':>10s} {'p95':>6s} | {'obst v rms':>10s} {'p95':>6s} {'EPE':>6s} | {'B/px':>4s}")
    for name, c in r["configs"].items():
        groups = [("overall", c["overall"])] + list(c["per_family"].items())
        for fam, g in groups:
            fl, sl, ob = g["floor"], g["floor_slow"], g["obstacle"]
            print(f"{name:14s} {fam:10s} {_fmt(g['aae_deg'], '6.3f')} "
                  f"{_fmt(g['epe_px'], '6.3f')} | {_fmt(fl['v_rms'], '11.4f')} "
                  f"{_fmt(fl['v_p95'], '6.4f')} | {_fmt(sl['v_rms'], '10.4f')} "
                  f"{_fmt(sl['v_p95'], '6.4f')} | {_fmt(ob['v_rms'], '10.4f')} "
                  f"{_fmt(ob['v_p95'], '6.4f')} {_fmt(ob['epe_px'], '6.3f')} | "
                  f"{c['memory_port']['bytes_per_pixel']:4d}")
