"""``ridgeflow flow``: flow fields of a sequence as .flo files and colour PNGs.

The command parses and prints; the work is :mod:`ridgeflow.sim.flow_files`.
"""

from __future__ import annotations

from ridgeflow.sim.cli.options import add_model_arguments
from ridgeflow.sim.flow_files import check_max_flow, write_flows
from ridgeflow.sim.cli.options import add_command
from ridgeflow.sim import flow_files

__all__ = ["add_parser"]


def add_parser(sub):
    p = add_command(sub, "flow", __doc__, "compute flow fields, write .flo and PNG files", flow_files.__doc__)
    p.add_argument("sequence", help="frame directory, video file, or a bundled name "
                                    "(yosemite, translating_tree, rubic)")
    p.add_argument("--out", required=True, help="output directory")
    add_model_arguments(p)
    p.add_argument("--max-flow", type=float, default=None,
                   help="flow magnitude at full colour saturation (default: per frame)")
    p.add_argument("--invalid-black", action="store_true",
                   help="paint pixels without a valid flow black")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_flow)


def run_flow(args):
    check_max_flow(args.max_flow)
    written = write_flows(args.sequence, args.out, args.model, args.config, args.backend,
                          args.max_flow, args.invalid_black, args.quiet)
    print(f"wrote {len(written) // 2} flow fields (.flo and .png) to {args.out}")
