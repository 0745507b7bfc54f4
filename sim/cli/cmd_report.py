"""``ridgeflow report``: the documentation's result tables, generated from measurements.

The command parses and prints; the work is :mod:`ridgeflow.sim.report`.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ridgeflow.sim import report as report_module
from ridgeflow.sim.cli.options import add_command
from ridgeflow.sim.errors import InputError

__all__ = ["add_parser"]


def add_parser(sub):
    p = add_command(sub, "report", __doc__, "regenerate the result tables of README and docs/",
                    report_module.__doc__)
    p.add_argument("--run", nargs="+", metavar="NAME",
                   help="first run these measurements ('all' for every one; see --list) and "
                        "keep their records in docs/results/")
    p.add_argument("--list", action="store_true",
                   help="list the measurements, their commands and rough durations")
    p.add_argument("--check", action="store_true",
                   help="only check that every table is what the records give (exit 1 if not)")
    p.add_argument("--root", type=Path, default=None,
                   help="the repository checkout to write into (default: the one ridgeflow "
                        "runs from)")
    p.set_defaults(func=run_report)


def run_report(args):
    root = args.root or report_module.REPO_ROOT
    if not (root / "README.md").exists() or not (root / "docs").is_dir():
        raise InputError(f"{root} is not a ridgeflow checkout (no README.md and docs/): "
                         f"ridgeflow report writes into the repository's documentation")
    results = root / "docs" / "results"
    names = report_module.MEASUREMENTS
    if args.list:
        for m in names.values():
            print(f"{m.name:36s} ~{m.minutes:4.0f} min  {m.command}")
        return 0
    if args.run:
        todo = list(names) if args.run == ["all"] else args.run
        unknown = [n for n in todo if n not in names]
        if unknown:
            raise InputError(f"unknown measurement {unknown[0]!r} (see ridgeflow report --list)")
        total = sum(names[n].minutes for n in todo)
        print(f"report: {len(todo)} measurements, roughly {total:.0f} minutes", file=sys.stderr)
        failed = []
        for i, n in enumerate(todo, 1):
            print(f"report: [{i}/{len(todo)}] {names[n].command}", file=sys.stderr, flush=True)
            try:
                rec = report_module.run_measurement(names[n], results,
                                                    log=lambda t: print(t, file=sys.stderr))
            except RuntimeError as exc:
                failed.append(n)
                print(f"report: {n} failed: {exc}", file=sys.stderr)
                continue
            if rec["exit_status"] != 0:
                failed.append(n)
        if failed:
            print(f"report: {len(failed)} measurement(s) exited non-zero or printed no JSON: "
                  f"{', '.join(failed)} (their records keep the exit status)", file=sys.stderr)
    if args.check:
        stale = report_module.check_tables(root, results)
        if stale:
            print("report: tables that differ from the records: " + ", ".join(stale))
            return 1
        print("report: every table is what the records give")
        return 0
    changed = report_module.render_tables(root, results)
    print(f"report: {len(changed)} file(s) rewritten"
          + (": " + ", ".join(str(p.relative_to(root)) for p in changed) if changed else ""))
    return 0
