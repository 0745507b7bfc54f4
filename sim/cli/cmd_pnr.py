"""``ridgeflow pnr``: routed timing on an ECP5-85F (Yosys synth_ecp5 + nextpnr-ecp5).

Builds a stage (or the whole sensor) at the given frame size, synthesises it
for ECP5, places and routes it out of context (no pins) on an LFE5U-85F,
speed 8, CABGA381, for a target clock, and prints the achieved clock
(``fmax_mhz``, the worst clock's), the utilisation of LUT4s, flip-flops, DSP
multipliers and block RAMs, and the critical path with its start and end
points.  A benchmark: a sensor at 1920x1080 takes a long while on a small
machine (progress on stderr).  Files (Verilog, netlist, logs, nextpnr's
report and report.json) go to ``build/pnr/<stage>_<config>_<W>x<H>/``.

Stages as for ``ridgeflow synth``: ``der``, ``ofc`` (frame stores outside by
default), ``flow`` (its stores on chip: only small frames fit), ``der+ofc``
(placed and routed separately: the worst clock, utilisation added),
``obstacles`` and ``sensor``.  The default target is 150 MHz for the sensor
and the obstacle pipeline (1080p60 needs 148.5 MHz at one pixel per clock),
200 MHz for the flow stages.
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

from ridgeflow.sim.errors import InputError, check_not_input
from ridgeflow.sim.toolchain.designs import STAGES, design_parts, require_hardware
from ridgeflow.sim.cli.options import (add_command, check_camera_file, check_data_width,
                                         check_frame_side, check_range)

__all__ = ["add_parser", "run_pnr", "format_pnr_report"]


def add_parser(sub):
    p = add_command(sub, "pnr", __doc__, "routed timing on ECP5 (Yosys + nextpnr-ecp5)", None)
    p.add_argument("--stage", default="sensor", choices=STAGES,
                   help="what to place and route (default: sensor)")
    p.add_argument("--config", default="paper", help="algorithm configuration (default: paper)")
    p.add_argument("--width", type=int, default=640, help="maximum frame width (default 640)")
    p.add_argument("--height", type=int, default=480, help="maximum frame height (default 480)")
    p.add_argument("--device", default="LFE5U-85F",
                   help="ECP5 part: LFE5U-85F (default), LFE5U-45F, LFE5U-25F")
    p.add_argument("--target-mhz", type=float,
                   help="clock to place and route for (default 150 for sensor / obstacles, "
                        "200 for the flow stages)")
    p.add_argument("--seed", type=int, default=1, help="nextpnr's seed (default 1)")
    p.add_argument("--router", default="router1", choices=("router1", "router2"),
                   help="nextpnr's router: router1 (its default, docs/timing.md's figures) "
                        "or router2 (nextpnr's newer router, often much faster on large designs)")
    p.add_argument("--camera", metavar="FILE",
                   help="camera.json of the obstacle pipeline (default: the ready-made "
                        "scenes' camera at --width x --height)")
    p.add_argument("--no-obstacles", action="store_true",
                   help="sensor: without the obstacle pipeline")
    p.add_argument("--data-width", type=int, default=128,
                   help="sensor: AXI4 data width of the frame stores (default 128)")
    p.add_argument("--store", choices=("onchip", "external"),
                   help="frame stores of der / ofc (default external; flow: onchip); "
                        "obstacles: its temporal vote's history (default onchip; external: "
                        "outside, as in the sensor)")
    p.add_argument("--yosys", default="auto", choices=("auto", "yowasp", "native"),
                   help="Yosys: yowasp (PyPI), native (yosys on PATH) or auto (yowasp first; default)")
    p.add_argument("--nextpnr", default="auto", choices=("auto", "yowasp", "native"),
                   help="nextpnr-ecp5: yowasp, native or auto (yowasp first; default)")
    p.add_argument("--timeout", type=float, default=None,
                   help="seconds per tool run (default: none)")
    p.add_argument("--out", help="output folder (default build/pnr/<stage>_<config>_<WxH>)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--table", nargs="+", metavar="REPORT",
                   help="print the timing table of earlier runs' report.json files "
                        "(Markdown, or with --json one row object each) and stop")
    p.set_defaults(func=run_pnr)


def _table(paths, as_json):
    from ridgeflow.sim.toolchain.pnr import markdown_table, timing_row
    rows = []
    for path in paths:
        try:
            rep = json.loads(Path(path).read_text())
            rows.append(timing_row(rep))
        except OSError as exc:
            raise InputError(f"cannot read {path}: {exc.strerror}") from None
        except (ValueError, KeyError, TypeError):
            raise InputError(f"{path} is not a report.json of ridgeflow pnr") from None
    print(json.dumps(rows) if as_json else markdown_table(rows))
    return 0


def _res(u):
    return f"{u['used']:>7,} / {u['total']:>6,} {u['percent']:6.2f} %"


def format_pnr_report(rep) -> str:
    """The human-readable summary of a report (place_and_route or combined)."""
    u = rep["utilisation"]
    title = rep.get("label") or rep["top"]
    fmax = rep["fmax_mhz"]
    verdict = "meets" if rep["meets_target"] else "misses"
    lines = [f"{title}: {rep['device']} speed {rep['speed']} {rep['package']}, out of context"
             + (f"  [{rep['combined']}]" if rep.get("combined") else ""),
             f"  fmax        {fmax:.2f} MHz ({verdict} the {rep['target_mhz']:g} MHz target"
             + (f"; worst part {rep['worst_part']}" if rep.get("worst_part") else "") + ")",
             f"  LUT4        {_res(u['lut4'])}",
             f"  flip-flops  {_res(u['ff'])}",
             f"  MULT18X18D  {_res(u['dsp'])}",
             f"  DP16KD      {_res(u['bram'])}"]
    cp = rep.get("critical_path")
    if cp and cp.get("start"):
        cells = (f"{cp['clk_to_q_ns']:.2f} clock to output, {cp['logic_cells_ns']:.2f} in "
                 f"{cp['logic_levels']} logic cells, {cp['setup_ns']:.2f} setup"
                 if "logic_cells_ns" in cp else
                 f"{cp['logic_ns']:.2f} in cells, {cp['logic_levels']} logic cells")
        lines += [f"  critical path {cp['delay_ns']:.2f} ns ({cells}, "
                  f"{cp['routing_ns']:.2f} routing)",
                  f"    from {cp['start']['signal']}  [{cp['start']['cell']}.{cp['start']['port']}]",
                  f"    to   {cp['end']['signal']}  [{cp['end']['cell']}.{cp['end']['port']}]"]
        if cp["modules"]:
            lines.append(f"    through {' -> '.join(cp['modules'])}")
    t = rep["tools"]
    lines.append(f"  tools: {t['yosys']['version']} ({t['yosys']['kind']}), "
                 f"{t['nextpnr']['version']} ({t['nextpnr']['kind']}), seed {rep['seed']}; "
                 f"{rep['seconds']['synth']:.0f} s synthesis, {rep['seconds']['pnr']:.0f} s "
                 f"place and route")
    return "\n".join(lines)


def run_pnr(args):
    from ridgeflow.golden.flow.config import get_config
    from ridgeflow.sim.toolchain.pnr import PnrError, find_nextpnr, get_ecp5, pnr_stage
    from ridgeflow.sim.toolchain.synth import SynthError, find_yosys
    if args.table:
        return _table(args.table, args.json)
    if args.width < 1 or args.height < 1:
        raise InputError("--width and --height must be positive")
    if args.target_mhz is not None and not (math.isfinite(args.target_mhz)
                                            and args.target_mhz > 0):
        raise InputError(f"--target-mhz must be positive, not {args.target_mhz:g}")
    if args.timeout is not None and not args.timeout > 0:
        raise InputError(f"--timeout must be positive, not {args.timeout:g}")
    check_frame_side(args.width, args.height)
    check_range("--seed", args.seed, 0)
    check_data_width(args.data_width)
    check_camera_file(args.camera, args.width, args.height)
    design_parts(args.stage, args.store)            # option errors before the tools are looked for
    try:
        dev = get_ecp5(args.device)
        cfg = get_config(args.config)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    size = f"{args.width}x{args.height}"
    name = re.sub(r"[^A-Za-z0-9]+", "_", args.stage)
    out = Path(args.out) if args.out else Path("build/pnr") / f"{name}_{cfg.name}_{size}"
    check_not_input(out, [args.camera])
    require_hardware(cfg, args.stage)
    try:
        ytool = find_yosys(args.yosys)
        ntool = find_nextpnr(args.nextpnr)
    except (SynthError, PnrError) as exc:
        raise InputError(str(exc)) from None
    try:
        result = pnr_stage(args.stage, cfg, args.width, args.height, out, store=args.store,
                           camera=args.camera, obstacles=not args.no_obstacles,
                           data_width=args.data_width, device=dev, target_mhz=args.target_mhz,
                           seed=args.seed, yosys=ytool, nextpnr=ntool, timeout=args.timeout,
                           router=args.router,
                           log=lambda text: print(text, file=sys.stderr, flush=True))
    except PnrError as exc:
        raise InputError(str(exc)) from None
    except OSError as exc:
        raise InputError(f"cannot write {out}: {exc.strerror}") from None
    if args.json:
        print(json.dumps(result))
        return 0
    for rep in result.get("part_reports") or []:
        print(format_pnr_report(rep))
        print()
    print(format_pnr_report(result))
    print(f"  files: {out}/ (report.json, pnr.log, pnr_report.json, synth.log)")
    return 0
