"""``ridgeflow build``: vendor build plans for the sensor core, or board builds.

``--device PART`` writes, under ``build/plan_<device>/`` by default, the
sensor's Verilog and the project files and scripts that Amaranth's Xilinx
platform generates for the part: ISE (XST, ngdbuild, map, par, bitgen) for
Virtex-II Pro and Virtex-4, Vivado for 7-series.  The core's ports stay
module ports (XST ``-iobuf NO``; Vivado ``synth_design -mode
out_of_context``), constrained to the clock ``--clock-mhz``; synthesis gives
a netlist to instantiate in a board design.  The vendor tools are not run.

``--board NAME`` builds for a real board of amaranth-boards (under
``build/board_<name>/``): a test pattern into the sensor (on-chip frame
stores, small frames: ``--width``/``--height``, default 64x48) on the board's
clock and reset button, with status LEDs (see
:mod:`ridgeflow.sim.toolchain.boards`).  ECP5 boards (``ulx3s-85f``,
``ecpix5-85f``) go all the way to a bitstream with the open tools (Yosys,
nextpnr-ecp5, ecppack from PyPI: the ``pnr`` extra), which takes a few
minutes; ``--plan-only`` writes the files without running them.  Xilinx
boards (``arty-a7-100t``, ``nexys4ddr``) get a Vivado build plan with the
board's pins and clock constraint.
"""

from __future__ import annotations

import json
import math
import sys

from ridgeflow.sim.errors import InputError, output_dir
from ridgeflow.sim.flow_source import config_or_error
from ridgeflow.sim.cli.options import (add_command, check_data_width, check_frame_side,
                                         check_range)

__all__ = ["add_parser", "run_build"]


def add_parser(sub):
    from ridgeflow.sim.toolchain.boards import BOARDS
    from ridgeflow.sim.toolchain.build_plan import DEVICES
    p = add_command(sub, "build", __doc__,
                    "write an ISE or Vivado project for the sensor, or build for a board", None)
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--device", help=f"part, for a core build plan ({', '.join(DEVICES)})")
    what.add_argument("--board", help=f"board of amaranth-boards ({', '.join(BOARDS)})")
    p.add_argument("--width", type=int, help="frame width (default 640; boards 64)")
    p.add_argument("--height", type=int, help="frame height (default 480; boards 48)")
    p.add_argument("--config", default="paper",
                   help="algorithm configuration (default paper)")
    p.add_argument("--data-width", type=int, default=256, help="AXI4 data width (--device)")
    p.add_argument("--clock-mhz", type=float, default=100.0,
                   help="clock constraint of a core plan (--device; a board has its own)")
    p.add_argument("--no-obstacles", action="store_true",
                   help="board: the sensor without the obstacle pipeline")
    p.add_argument("--plan-only", action="store_true",
                   help="board: write the build files, do not run the open tools")
    p.add_argument("--tools", default="auto", choices=("auto", "yowasp", "native"),
                   help="board: the open tools, yowasp (PyPI) or native ones on PATH")
    p.add_argument("--seed", type=int, default=1, help="board: nextpnr's seed")
    p.add_argument("--out", help="output folder (default build/plan_<device> or "
                                 "build/board_<board>)")
    p.add_argument("--json", action="store_true", help="board: print one JSON object")
    p.set_defaults(func=run_build)


def run_build(args):
    from ridgeflow.sim.toolchain.designs import require_hardware
    cfg = config_or_error(args.config)
    require_hardware(cfg, "sensor")
    for name in ("width", "height"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise InputError(f"--{name} must be positive, not {value}")
    check_frame_side(args.width, args.height)
    check_range("--seed", args.seed, 0)
    check_data_width(args.data_width)
    if not (math.isfinite(args.clock_mhz) and args.clock_mhz > 0):
        raise InputError(f"--clock-mhz must be positive, not {args.clock_mhz}")
    if args.board is not None:
        return _run_board(args, cfg)
    from ridgeflow.sim.toolchain.build_plan import write_build_plan
    out = output_dir(args.out or f"build/plan_{args.device}", "plan folder")
    try:
        files = write_build_plan(args.device, out, cfg, args.width or 640, args.height or 480,
                                 args.data_width, args.clock_mhz * 1e6)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    for f in files:
        print(f)


def _run_board(args, cfg):
    from ridgeflow.sim.toolchain.boards import BOARDS, build_board
    if args.board not in BOARDS:
        raise InputError(f"unknown board {args.board!r} (known: {', '.join(BOARDS)})")
    width, height = args.width or 64, args.height or 48
    if width < 2 or height < 2:
        raise InputError(f"a board's frames must be at least 2x2, not {width}x{height}")
    out = output_dir(args.out or f"build/board_{args.board}", "board folder")
    spec = BOARDS[args.board]
    if spec.flow == "open" and not args.plan_only:
        print(f"build: {spec.title}: Yosys, nextpnr-ecp5 and ecppack in {out} "
              f"(tens of minutes) ...", file=sys.stderr, flush=True)
    try:
        result = build_board(args.board, out, cfg, width, height,
                             obstacles=not args.no_obstacles, run=not args.plan_only,
                             tools=args.tools, seed=args.seed)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    except OSError as exc:
        raise InputError(f"cannot write {out}: {exc}") from None
    except Exception as exc:            # the build script failed (amaranth raises its error)
        if type(exc).__name__ in ("BuildError", "CalledProcessError"):
            raise InputError(f"the {args.board} build failed: {exc} (logs in {out})") from None
        raise
    if args.json:
        print(json.dumps(result))
        return 0
    for f in result["files"]:
        print(f)
    if result["bitstream"]:
        print(f"bitstream: {result['bitstream']}")
    if result.get("routed"):
        r = result["routed"]
        print(f"routed: {r['fmax_mhz']:.2f} MHz on {r['clock']} "
              f"({'meets' if r['meets_target'] else 'misses'} the board's {r['target_mhz']:g} MHz)")
    return 0
