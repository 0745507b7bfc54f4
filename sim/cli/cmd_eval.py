"""``ridgeflow eval``: score a flow source against ground truth.

The command parses and prints; the work is :mod:`ridgeflow.sim.evaluation`.
"""

from __future__ import annotations

import json

from ridgeflow.sim.cli.options import add_model_arguments
from ridgeflow.sim.evaluation import evaluate
from ridgeflow.sim.cli.options import add_command
from ridgeflow.sim import evaluation

__all__ = ["add_parser"]


def add_parser(sub):
    p = add_command(sub, "eval", __doc__, "score flow against ground truth", evaluation.__doc__)
    p.add_argument("sequence", help="frame directory, or the bundled 'yosemite'")
    p.add_argument("--gt", help="ground truth .flo (default for yosemite: yos9_gt.flo)")
    p.add_argument("--at", help="file name of the frame the ground truth belongs to")
    p.add_argument("--border", type=int, default=None,
                   help="excluded border in pixels (default 8)")
    p.add_argument("--sky", action="store_true",
                   help="exclude ground truth equal to (2, 0), Yosemite's sky "
                        "(always on for the bundled yosemite)")
    add_model_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_eval)


def run_eval(args):
    r = evaluate(args.sequence, args.gt, args.at, args.border, args.sky,
                 args.model, args.config, args.backend)
    if args.json:
        print(json.dumps(r))
    else:
        print(f"{r['sequence']} {r['frame']}: {r['config']} ({r['model']}) "
              f"AAE {r['aae_deg']:.3f} +- {r['aae_std_deg']:.3f} deg, "
              f"EPE {r['epe_px']:.3f} px, density {100 * r['density']:.1f} % "
              f"over {r['pixels']} pixels")
