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
import re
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
    "ridgeflow.sim.cli.cmd_sparsification",
    "ridgeflow.sim.cli.cmd_report",
]


#: An option value that argparse would take for an option: ``-`` then a digit or ``.``.
_NEGATIVE_LOOKING = re.compile(r"-[0-9.]")


class _OneLineErrors(argparse.ArgumentParser):
    """argparse with its usage errors as one line ``ridgeflow: error: ...``, status 2."""

    def parse_known_args(self, args=None, namespace=None):
        if args is not None:
            args = self._values_joined(list(args))
        return super().parse_known_args(args, namespace)

    def _values_joined(self, args):
        """``--opt VALUE`` as ``--opt=VALUE`` where VALUE looks negative, ``-`` then a
        digit or a point (``--resize -10x20``, ``--box -0.5,2,...``, ``--frames -5:``):
        argparse would take VALUE for an option; joined, it reaches the option's own
        check as a value.  Anything else after ``-`` (a mistyped option) stays an
        option."""
        out, i = [], 0
        while i < len(args):
            a = args[i]
            action = self._option_string_actions.get(a)
            if (action is not None and action.nargs is None and i + 1 < len(args)
                    and _NEGATIVE_LOOKING.match(args[i + 1])):
                out.append(f"{a}={args[i + 1]}")
                i += 2
                continue
            out.append(a)
            if a == "--":
                out += args[i + 1:]
                break
            i += 1
        return out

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


def _silence_unused_elaboratables():
    """The program ends on a user's error: Amaranth's ``created but never used``
    warnings of the abandoned design, printed at exit, would follow the one error
    line; silence them, as Amaranth itself does when a program ends on an exception.
    Only for the program (``argv`` None), not for callers of :func:`main` in-process,
    whose later designs keep their warnings."""
    unused = sys.modules.get("amaranth._unused")
    if unused is not None:
        unused.MustUse._MustUse__silence = True


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args.func(args)
    except InputError as exc:
        print(f"ridgeflow: error: {exc}", file=sys.stderr)
        if argv is None:
            _silence_unused_elaboratables()
        return 2
    except KeyboardInterrupt:
        print("ridgeflow: interrupted", file=sys.stderr)
        return 130
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
