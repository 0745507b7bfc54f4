"""``ridgeflow sparsification``: the error of the flow core's most confident pixels.

The command parses and prints; the work is :mod:`ridgeflow.sim.sparsification`.
"""

from __future__ import annotations

import json

from ridgeflow.sim import sparsification as sparsification_module
from ridgeflow.sim.cli.options import add_command, add_model_arguments
from ridgeflow.sim.sparsification import sparsification

__all__ = ["add_parser"]


def add_parser(sub):
    p = add_command(sub, "sparsification", __doc__,
                    "error of the most confident pixels (the confidence's sparsification)",
                    sparsification_module.__doc__)
    p.add_argument("sequence", help="frame directory, a scene of 'ridgeflow scene', or the "
                                    "bundled 'yosemite'")
    p.add_argument("--gt", help="ground truth .flo (default for yosemite: yos9_gt.flo)")
    p.add_argument("--at", help="file name of the frame the ground truth belongs to")
    p.add_argument("--border", type=int, default=None,
                   help="excluded border in pixels (default 8)")
    p.add_argument("--sky", action="store_true",
                   help="exclude ground truth equal to (2, 0), Yosemite's sky "
                        "(always on for the bundled yosemite)")
    add_model_arguments(p, hdl=False)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_sparsification)


def run_sparsification(args):
    r = sparsification(args.sequence, args.gt, args.at, args.border, args.sky,
                       args.model, args.config)
    if args.json:
        print(json.dumps(r))
        return
    print(f"{r['sequence']}: {r['config']} ({r['model']}), {r['fields']} field(s), "
          f"{r['pixels']} pixels")
    print(f"{'most confident':>14s} {'pixels':>8s} {'AAE deg':>8s} {'EPE px':>8s} "
          f"{'min conf':>8s} {'oracle EPE':>10s}")
    for row in r["fractions"]:
        print(f"{100 * row['fraction']:13.0f}% {row['pixels']:8d} {row['aae_deg']:8.3f} "
              f"{row['epe_px']:8.4f} {row['min_confidence']:8d} {row['oracle_epe_px']:10.4f}")
    if r.get("half_epe_ratio") is not None:
        print(f"most confident half / all: EPE {r['half_epe_ratio']:.3f}, "
              f"AAE {r['half_aae_ratio']:.3f} (target <= 0.5)")
