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


from ridgeflow.sim.errors import InputError, output_dir
from ridgeflow.sim.flow_source import config_or_error
from ridgeflow.sim.cli.options import add_command

__all__ = ["add_parser", "run_build"]


def add_parser(sub):
    from ridgeflow.sim.toolchain.build_plan import DEVICES
    p = add_command(sub, "build", __doc__, "write an ISE or Vivado project for the sensor", None)
    p.add_argument("--device", required=True, help=f"part ({', '.join(DEVICES)})")
    p.add_argument("--width", type=int, default=640,
                   help="largest frame width the core takes (default 640)")
    p.add_argument("--height", type=int, default=480,
                   help="largest frame height (default 480)")
    p.add_argument("--config", default="paper",
                   help="algorithm configuration (default paper)")
    p.add_argument("--data-width", type=int, default=256, help="AXI4 data width")
    p.add_argument("--clock-mhz", type=float, default=100.0,
                   help="clock constraint in MHz (default 100)")
    p.add_argument("--out", help="output folder (default build/plan_<device>)")
    p.set_defaults(func=run_build)


def run_build(args):
    from ridgeflow.sim.toolchain.build_plan import write_build_plan
    cfg = config_or_error(args.config)
    out = output_dir(args.out or f"build/plan_{args.device}", "plan folder")
    if args.clock_mhz <= 0:
        raise InputError(f"--clock-mhz must be positive, not {args.clock_mhz}")
    try:
        files = write_build_plan(args.device, out, cfg, args.width, args.height,
                                 args.data_width, args.clock_mhz * 1e6)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    for f in files:
        print(f)
