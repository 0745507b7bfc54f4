"""``ridgeflow export``: the Verilog of a stage top, with AXI4-Stream video ports.

The stage top comes from :func:`ridgeflow.hdl.flow.stage_tops.build_stage` (``stage`` one of
``der``, ``ofc``, ``flow``; ``config`` a :class:`ridgeflow.golden.flow.config.FlowConfig`;
``max_width`` / ``max_height`` the elaboration maxima, the largest frame the
hardware takes; the frame size itself is a run-time input).  The file is
``<out>/<name>.v`` (default name ``ridgeflow_<stage>``); see :mod:`ridgeflow.sim.toolchain.export`
for the ports and the TDATA packing.  ``--family`` only annotates the header
for now (the Verilog is the same for every family; family-specific choices
such as DSP packing happen in synthesis).  ``--lint`` also runs
``verilator --lint-only -Wall`` (with the documented waivers) and
``iverilog -g2005`` on the result.
"""

from __future__ import annotations

from pathlib import Path

from ridgeflow.sim.errors import InputError
from ridgeflow.sim.toolchain.designs import build_design, require_hardware
from ridgeflow.sim.toolchain.export import (FAMILIES, LINT_WAIVERS, ToolError, export_verilog,
                                            iverilog_compile, lint)
from ridgeflow.sim.cli.options import add_command, check_data_width, check_frame_side

__all__ = ["add_parser", "run_export", "STAGES"]

STAGES = ("der", "ofc", "flow", "sensor")


def add_parser(sub):
    p = add_command(sub, "export", __doc__, "write a stage top's Verilog with AXI4-Stream video ports", None)
    p.add_argument("--out", type=Path, default=Path("build/verilog"),
                   help="output directory (default build/verilog)")
    p.add_argument("--stage", choices=STAGES, default="sensor",
                   help="sensor: the whole sensor with its frame stores behind an AXI4 "
                        "master (default); der: derivative pipeline; ofc: flow pipeline; "
                        "flow: the flow core with its frame stores on chip (small frames "
                        "only: at 640x480 they are 2 x 307,200-word memories)")
    p.add_argument("--width", type=int, default=640,
                   help="largest frame width the hardware takes (default 640)")
    p.add_argument("--height", type=int, default=480,
                   help="largest frame height (default 480)")
    p.add_argument("--config", default="paper", help="flow configuration (default paper)")
    p.add_argument("--family", choices=FAMILIES, default="generic",
                   help="target FPGA family, recorded in the header only (default generic)")
    p.add_argument("--name", default=None,
                   help="Verilog module and file name (default ridgeflow_<stage>)")
    p.add_argument("--store", choices=("onchip", "external"), default=None,
                   help="frame stores: 'external' exposes the store's lockstep stream as "
                        "the input port (default for der and ofc); 'onchip' puts them in "
                        "block RAM (default for flow: for small frames; a 640x480 flow "
                        "export then holds 2 x 307,200-word memories); obstacles: "
                        "'external' puts the temporal vote's history outside, behind "
                        "hist_o / hist_i (default onchip)")
    p.add_argument("--data-width", type=int, default=None,
                   help="sensor: AXI4 data width of the external frame store (default 256)")
    p.add_argument("--lint", action="store_true",
                   help="also lint with Verilator and compile with Icarus Verilog")
    p.set_defaults(func=run_export)
    return p


def run_export(args):
    from ridgeflow.golden.flow.config import CONFIGS
    if args.config not in CONFIGS:
        raise InputError(f"unknown configuration {args.config!r} (known: "
                       f"{', '.join(sorted(CONFIGS))})")
    for what, v in (("width", args.width), ("height", args.height)):
        if v < 1:
            raise InputError(f"frame {what} must be a positive integer, not {v}")
    require_hardware(CONFIGS[args.config], args.stage)
    name = args.name or f"ridgeflow_{args.stage}"
    if args.stage != "sensor" and args.data_width is not None:
        raise InputError("--data-width applies to --stage sensor only")
    check_data_width(args.data_width)
    check_frame_side(args.width, args.height)
    try:
        store = args.store or ("onchip" if args.stage in ("flow", "obstacles") else "external")
        if args.stage == "sensor":
            from ridgeflow.sim.toolchain.export_sensor import export_sensor
            files = export_sensor(name, args.out, CONFIGS[args.config], args.width,
                                  args.height, store, args.data_width or 256, args.family)
        else:
            top = build_design(args.stage, store, CONFIGS[args.config], args.width,
                               args.height)
            files = export_verilog(top, name, args.out, family=args.family,
                                   info={"stage": args.stage, "config": args.config,
                                         "store": store, "max_width": args.width,
                                         "max_height": args.height})
    except (ValueError, TypeError) as exc:
        raise InputError(str(exc)) from None
    except OSError as exc:
        raise InputError(f"cannot write {args.out}: {exc.strerror}") from None
    for f in files:
        print(f)
    if args.lint:
        try:
            lint(files[0])
            iverilog_compile(files[0])
        except ToolError as exc:
            raise InputError(str(exc)) from None
        print(f"lint: {files[0]}: verilator --lint-only -Wall clean (waivers "
              f"{', '.join(w.removeprefix('-Wno-') for w in LINT_WAIVERS)}, also in the "
              f"file), iverilog -g2005 compiles it")
    return 0
