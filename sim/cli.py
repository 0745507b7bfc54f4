"""The ``ridgeflow`` command-line tool.

Each sub-command lives in its own module ``sim/cmd_<name>.py`` that defines
``add_parser(subparsers)`` (registers the sub-command and sets ``func``) and the
function it runs.  Errors a user can cause are raised as :class:`CLIError` and
printed as one line ``ridgeflow: error: ...`` with exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ["main", "CLIError"]

#: Sub-command modules, in the order ``ridgeflow --help`` lists them.
COMMAND_MODULES = [
    "sim.cmd_demo",
    "sim.cmd_eval",
    "sim.cmd_flow",
    "sim.cmd_sim",
    "sim.cmd_export",
    "sim.cmd_compare",
    "sim.cmd_build",
    "sim.cmd_synth",
    "sim.cmd_bench",
    "sim.cmd_sweep",
    "sim.cmd_bench_opencv",
    "sim.cmd_scene",
    "sim.cmd_obstacles",
]


class CLIError(Exception):
    """An error caused by the user's input: printed as one line, exit status 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ridgeflow",
        description="Tensor-based optical flow with a ridge estimator, and obstacle "
                    "detection: golden models, Amaranth hardware, cycle simulation.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:       # not written yet on this branch
                continue
            raise
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args.func(args)
    except CLIError as exc:
        print(f"ridgeflow: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ridgeflow: interrupted", file=sys.stderr)
        return 130
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
