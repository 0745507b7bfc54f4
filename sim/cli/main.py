"""The ``ridgeflow`` command-line tool.

Each sub-command lives in its own module ``sim/cli/cmd_<name>.py`` that defines
``add_parser(subparsers)`` (registers the sub-command and sets ``func``) and the
function it runs, which parses, calls the library and prints: the work itself is
in the library (``ridgeflow.sim`` and below).  Errors a user can cause, bad
options included, are printed as one line ``ridgeflow: error: ...`` with exit
status 2 (:class:`ridgeflow.sim.errors.InputError`, and argparse's own errors).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ridgeflow.sim.errors import InputError

__all__ = ["main", "build_parser", "COMMAND_MODULES"]

#: Sub-command modules, in the order ``ridgeflow --help`` lists them.
COMMAND_MODULES = [
    "ridgeflow.sim.cli.cmd_demo",
    "ridgeflow.sim.cli.cmd_eval",
    "ridgeflow.sim.cli.cmd_flow",
    "ridgeflow.sim.cli.cmd_sim",
    "ridgeflow.sim.cli.cmd_export",
    "ridgeflow.sim.cli.cmd_package",
    "ridgeflow.sim.cli.cmd_compare",
    "ridgeflow.sim.cli.cmd_build",
    "ridgeflow.sim.cli.cmd_synth",
    "ridgeflow.sim.cli.cmd_pnr",
    "ridgeflow.sim.cli.cmd_bench",
    "ridgeflow.sim.cli.cmd_sweep",
    "ridgeflow.sim.cli.cmd_bench_opencv",
    "ridgeflow.sim.cli.cmd_scene",
    "ridgeflow.sim.cli.cmd_obstacles",
    "ridgeflow.sim.cli.cmd_obstacle_bench",
    "ridgeflow.sim.cli.cmd_flow_bench",
    "ridgeflow.sim.cli.cmd_report",
]


class _OneLineErrors(argparse.ArgumentParser):
    """argparse with its usage errors as one line ``ridgeflow: error: ...``, status 2."""

    def error(self, message):
        sub = self.prog.removeprefix("ridgeflow").strip()
        where = f"{sub}: " if sub else ""
        hint = f" (see ridgeflow {sub + ' ' if sub else ''}--help)"
        print(f"ridgeflow: error: {where}{message}{hint}", file=sys.stderr)
        sys.exit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _OneLineErrors(
        prog="ridgeflow",
        description="Tensor-based optical flow with a ridge estimator, and obstacle "
                    "detection: golden models, Amaranth hardware, cycle simulation.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND",
                                parser_class=_OneLineErrors)
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args.func(args)
    except InputError as exc:
        print(f"ridgeflow: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ridgeflow: interrupted", file=sys.stderr)
        return 130
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
