"""``ridgeflow compare FILE.vcd DIR``: a waveform's output stream against the golden model.

Reads the output stream of ``FILE.vcd`` (either backend; the signals are named
in the sidecar ``FILE.vcd.json`` that the run wrote, see
:mod:`ridgeflow.sim.harness.vcd_compare`), recomputes the expected output frames from the input
frames in ``DIR`` with :func:`ridgeflow.sim.harness.stage_run.expected_frames_from_sidecar`
(the sidecar records the stage, configuration, crop and frames of the run) and
compares them pixel by pixel.  ``--json`` prints one object: ``ok``,
``mismatches``, ``frames``, ``frames_expected``, ``pixels``, ``transfers``,
``mismatches_by_frame``, ``first_mismatches`` (``[{frame, row, col, got,
expected}]``), ``shape_mismatches``, ``framing_error``, ``backend``, ``vcd``.
Exit status 1 on any mismatch, 0 when the waveform matches.
"""

from __future__ import annotations

import json
from pathlib import Path

from ridgeflow.sim.errors import InputError
from ridgeflow.sim.harness.vcd_compare import compare_vcd, load_sidecar, sidecar_path
from ridgeflow.sim.cli.options import add_command, check_range

__all__ = ["add_parser", "run_compare"]


def add_parser(sub):
    p = add_command(sub, "compare", __doc__, "check a waveform's output stream against the golden model", None)
    p.add_argument("vcd", type=Path, metavar="FILE.vcd", help="the waveform")
    p.add_argument("input_dir", type=Path, metavar="DIR", help="the run's input frames")
    p.add_argument("--sidecar", type=Path, default=None,
                   help="the run's sidecar (default FILE.vcd.json)")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    p.add_argument("--max-listed", type=int, default=10, metavar="N",
                   help="mismatches listed in first_mismatches (default 10)")
    p.set_defaults(func=run_compare)
    return p


def run_compare(args):
    check_range("--max-listed", args.max_listed, 0)
    if not args.vcd.is_file():
        raise InputError(f"no waveform {args.vcd}")
    side_path = args.sidecar or sidecar_path(args.vcd)
    if not Path(side_path).is_file():
        raise InputError(f"no sidecar {side_path} (written next to the VCD by a --vcd run)")
    try:
        side = load_sidecar(side_path)
    except (ValueError, OSError) as exc:
        raise InputError(f"cannot read the sidecar {side_path}: {exc}") from None
    if not isinstance(side, dict):
        raise InputError(f"the sidecar {side_path} is not one of a --vcd run (not a JSON "
                         f"object)")
    try:
        from ridgeflow.sim.harness.stage_run import expected_frames_from_sidecar
    except ModuleNotFoundError as exc:
        if exc.name != "ridgeflow.sim.harness.stage_run":
            raise
        raise InputError("the golden recomputation (ridgeflow.sim.harness.stage_run) is not available in this "
                       "checkout") from None
    try:
        expected = expected_frames_from_sidecar(side, args.input_dir)
        report = compare_vcd(args.vcd, expected, side, max_listed=args.max_listed)
    except KeyError as exc:
        raise InputError(f"{args.vcd}: {exc.args[0]}") from None
    except (ValueError, OSError) as exc:
        raise InputError(f"{args.vcd}: {exc}") from None
    if args.json:
        print(json.dumps(report))
    else:
        state = "matches" if report["ok"] else "DOES NOT match"
        print(f"{args.vcd}: {state} the golden model: {report['frames']} of "
              f"{report['frames_expected']} frames, {report['mismatches']} mismatched pixels")
        if report["framing_error"]:
            print(f"  framing error: {report['framing_error']}")
        for s in report["shape_mismatches"]:
            print(f"  frame {s['frame']}: got {s['got']}, expected {s['expected']}")
        for m in report["first_mismatches"]:
            print(f"  frame {m['frame']} row {m['row']} col {m['col']}: got {m['got']}, "
                  f"expected {m['expected']}")
    return 0 if report["ok"] else 1
