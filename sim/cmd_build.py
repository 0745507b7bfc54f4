"""``ridgeflow build``: vendor build plans (ISE or Vivado project) for the sensor.

Writes, under ``build/plan_<device>/`` by default, the sensor's Verilog and the
project files and scripts that Amaranth's Xilinx platform generates for the
part: ISE (XST, ngdbuild, map, par, bitgen) for Virtex-II Pro and Virtex-4,
Vivado for 7-series.  The core's ports stay module ports (XST ``-iobuf NO``;
Vivado ``synth_design -mode out_of_context``), constrained to the clock
``--clock-mhz``; synthesis gives a netlist to instantiate in a board design.
The vendor tools are not run.
"""

from __future__ import annotations

from pathlib import Path

from .cli import CLIError
from .flow_source import config_or_error

__all__ = ["add_parser", "run_build"]


def add_parser(sub):
    from .build_plan import DEVICES
    p = sub.add_parser("build", help="write an ISE or Vivado project for the sensor",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("--device", required=True, help=f"part ({', '.join(DEVICES)})")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--config", default="paper")
    p.add_argument("--data-width", type=int, default=256, help="AXI4 data width")
    p.add_argument("--clock-mhz", type=float, default=100.0)
    p.add_argument("--out", help="output folder (default build/plan_<device>)")
    p.set_defaults(func=run_build)


def run_build(args):
    from .build_plan import write_build_plan
    cfg = config_or_error(args.config)
    out = Path(args.out or f"build/plan_{args.device}")
    if args.clock_mhz <= 0:
        raise CLIError(f"--clock-mhz must be positive, not {args.clock_mhz}")
    try:
        files = write_build_plan(args.device, out, cfg, args.width, args.height,
                                 args.data_width, args.clock_mhz * 1e6)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    for f in files:
        print(f)
