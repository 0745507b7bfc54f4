"""``ridgeflow demo``: the main job on bundled data, everything under one folder.

The command parses and prints; the work is :mod:`ridgeflow.sim.demo`.
"""

from __future__ import annotations

from ridgeflow.golden.flow.config import config_names
from ridgeflow.sim.demo import demo
from ridgeflow.sim.cli.options import add_command
from ridgeflow.sim.errors import check_not_input
from ridgeflow.sim.sequences import BUNDLED
from ridgeflow.sim import demo as demo_module

__all__ = ["add_parser", "run_demo"]


def add_parser(sub):
    p = add_command(sub, "demo", __doc__, "score and picture the bundled Yosemite", demo_module.__doc__)
    p.add_argument("--out", default="build/demo", help="output folder (default build/demo)")
    p.add_argument("--hardware", action="store_true",
                   help="also picture the flow of the simulated hardware (Verilator)")
    p.add_argument("--config", action="append", choices=config_names(), metavar="NAME",
                   help="only this configuration (repeatable; default: all of "
                        f"{', '.join(config_names())})")
    p.set_defaults(func=run_demo)


def run_demo(args):
    yos = BUNDLED["yosemite"]
    check_not_input(args.out, [yos["dir"], yos["gt"]])
    demo(args.out, args.config, args.hardware)
