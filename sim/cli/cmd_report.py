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
                   help="only check that every table is what the records give and that no "
                        "record is older than the last change to the code it measures "
                        "(exit 1 if not)")
    p.add_argument("--root", type=Path, default=None,
                   help="the ridgeflow git checkout to read and write (default: the one "
                        "that holds the current directory)")
    p.set_defaults(func=run_report)


def run_report(args):
    names = report_module.MEASUREMENTS
    if args.list:
        for m in names.values():
            print(f"{m.name:36s} ~{m.minutes:4.0f} min  {m.command}")
        return 0
    if args.root is not None and not args.root.is_dir():
        raise InputError(f"--root {args.root}: no such folder")
    root = report_module.find_root(args.root)
    results = report_module.results_dir_of(root)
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
                rec = report_module.run_measurement(names[n], root, results,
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
        differ = report_module.check_tables(root, results)
        stale = report_module.stale_rows(root, results)
        for line in stale:
            print(f"report: {line}")
        if differ:
            print("report: tables that differ from the records (run `ridgeflow report`): "
                  + ", ".join(differ))
        if differ or stale:
            return 1
        print("report: every table is what the records give, and every record is current")
        return 0
    changed = report_module.render_tables(root, results)
    print(f"report: {len(changed)} file(s) rewritten"
          + (": " + ", ".join(str(p.relative_to(root)) for p in changed) if changed else ""))
    return 0
