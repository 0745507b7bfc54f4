"""``ridgeflow package``: the sensor as a drop-in IP (Vivado, IP-XACT, FuseSoC, C).

Writes into ``--out`` the sensor's Verilog (external frame stores on an AXI4 master,
``aclk`` / ``aresetn`` by default, Vivado interface attributes on every port), an
IEEE 1685-2014 ``component.xml`` (bus interfaces, the register memory map, the
generation parameters, the file sets), a FuseSoC core ``ridgeflow_sensor.core``
(targets ``lint``, ``sim``, ``synth``), its self-checking test bench with a short
golden stream (``tb/``: a ready-made ground-vehicle scene, ``--tb-frames`` frames,
expected outputs from the golden models), the C header of the registers, their
SystemRDL source and the C driver (``sw/``) and the register map as HTML
(``doc/registers/index.html``); then parses ``component.xml`` back and checks its
ports, interfaces and registers against the design, and prints the files and what to
do next in Vivado, in C and with FuseSoC.  See :mod:`ridgeflow.sim.toolchain.package`
and docs/ip.md.

The bench simulates every pixel of the whole sensor in Icarus.  By default
(``--testbench small``) its frames are 32x24 (at most the core's size): for a larger
core the package holds the same IP generated at the bench's size for it, and the
FuseSoC ``sim`` target runs in about a minute.  ``--testbench full`` simulates the
packaged core itself at its full frame size (hours at 640x480);
``--testbench-size WxH`` picks another bench size; ``--tb-frames 0`` writes no bench
and no ``sim`` target.
"""

from __future__ import annotations

from pathlib import Path

from ridgeflow.sim.errors import InputError, check_not_input
from ridgeflow.sim.cli.options import (add_command, check_camera_file, check_data_width,
                                         check_frame_side)

__all__ = ["add_parser", "run_package"]


def add_parser(sub):
    p = add_command(sub, "package", __doc__,
                    "write the sensor as an IP: Verilog, IP-XACT, FuseSoC core, C header "
                    "and driver", "ridgeflow.sim.toolchain.package")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--config", default="paper", help="flow configuration (default paper)")
    p.add_argument("--width", type=int, default=640,
                   help="largest frame width (default 640; with the obstacle pipeline the "
                        "frame size)")
    p.add_argument("--height", type=int, default=480, help="largest frame height (default 480)")
    p.add_argument("--data-width", type=int, default=256,
                   help="AXI4 data width of the frame stores (default 256)")
    p.add_argument("--camera", metavar="FILE",
                   help="camera.json of the obstacle pipeline (default: the ready-made "
                        "scenes' camera at --width x --height)")
    p.add_argument("--no-obstacles", action="store_true",
                   help="the flow sensor alone (no obstacle pipeline, no mask stream)")
    p.add_argument("--reset", choices=("aresetn", "rst"), default="aresetn",
                   help="aresetn: aclk and an active-low reset, as AXI IP (default); "
                        "rst: clk and an active-high reset")
    p.add_argument("--name", default="ridgeflow_sensor",
                   help="Verilog module name (default ridgeflow_sensor)")
    p.add_argument("--testbench", choices=("small", "full"), default="small",
                   help="small: the bench's frames are 32x24 or the core's size if smaller, "
                        "simulated on the IP generated at that size (default); full: the "
                        "packaged core at its full frame size (slow in Icarus)")
    p.add_argument("--testbench-size", metavar="WxH", type=_size,
                   help="frame size of the bench's frames (at most the core's; the core's "
                        "own size is --testbench full)")
    p.add_argument("--tb-frames", type=int, default=None,
                   help="frames of the test bench's golden stream (default: the obstacle "
                        "mask's window + 1, or the flow's + 1 without obstacles; 0: no "
                        "bench, no sim target)")
    p.set_defaults(func=run_package)
    return p


def _size(text):
    import argparse
    w, sep, h = text.partition("x")
    if not (sep and w.isdigit() and h.isdigit()):
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT (e.g. 64x48), not {text!r}")
    return int(w), int(h)


def bench_size(args, cfg):
    """The bench's frame size for the options."""
    from ridgeflow.hdl.flow.ridge import min_width
    from ridgeflow.sim.harness.testbench_vectors import SMALL_BENCH_SIZE
    if args.testbench_size is not None:
        if args.testbench == "full":
            raise InputError("--testbench full and --testbench-size exclude each other")
        w, h = args.testbench_size
        if not (1 <= w <= args.width and 1 <= h <= args.height):
            raise InputError(f"--testbench-size {w}x{h} must fit the core's "
                             f"{args.width}x{args.height}")
        if w < min_width(cfg):
            raise InputError(f"--testbench-size {w}x{h} is narrower than the flow "
                             f"pipeline's minimum width {min_width(cfg)}")
        return w, h
    if args.testbench == "full":
        return args.width, args.height
    return min(SMALL_BENCH_SIZE[0], args.width), min(SMALL_BENCH_SIZE[1], args.height)


def next_steps(out, summary, name) -> list[str]:
    """What a user does with the package: Vivado, C, FuseSoC (the lines the command
    prints last)."""
    from ridgeflow.sim.toolchain.package import VERSION
    from ridgeflow.sim.toolchain.register_docs import HEADER_NAME
    bench = summary["bench"]
    lines = [
        "next steps:",
        f"  Vivado: Add Sources > {out / f'{name}.v'}; in a block design, right-click > Add "
        f"Module > {name} (the ports carry Vivado's interface attributes: s_axis_video, "
        f"m_axis_flow, m_axi, s_axi_ctrl, ...); connect as in docs/ip.md",
        f"  Vivado address editor: s_axi_ctrl's registers; m_axi needs a segment of "
        f"{summary['memory_bytes']:,} bytes, addressed from 0",
        f"  C: {out / 'sw' / HEADER_NAME} (registers) and {out / 'sw'}/ridgeflow_driver.[ch] "
        f"(driver); their source is {out / 'sw' / 'registers.rdl'} (SystemRDL)",
        f"  IP-XACT tools (Kactus2, ...): {out / 'component.xml'}",
        f"  FuseSoC: fusesoc library add ridgeflow {out.resolve()}; fusesoc run --target "
        + (f"sim ridgeflow:ip:{name}:{VERSION} (the bench: {bench['frames']} frames of "
           f"{bench['width']}x{bench['height']})" if bench else
           f"lint ridgeflow:ip:{name}:{VERSION} (no bench: --tb-frames 0)"),
    ]
    return lines


def run_package(args):
    from ridgeflow.golden.flow.config import CONFIGS
    from ridgeflow.golden.obstacle.model import ObstacleParams
    from ridgeflow.sim.toolchain.designs import load_camera, require_hardware
    from ridgeflow.sim.toolchain.export import ToolError
    from ridgeflow.sim.toolchain.export import _check_name as check_module_name
    from ridgeflow.sim.harness.testbench_vectors import testbench_vectors
    from ridgeflow.sim.toolchain.package import package
    if args.config not in CONFIGS:
        raise InputError(f"unknown configuration {args.config!r} (known: "
                         f"{', '.join(sorted(CONFIGS))})")
    for what, v in (("width", args.width), ("height", args.height)):
        if not 1 <= v <= 65535:
            raise InputError(f"frame {what} must be an integer in [1, 65535], not {v}")
    if args.tb_frames is not None and args.tb_frames < 0:
        raise InputError(f"--tb-frames must be 0 or more, not {args.tb_frames}")
    if args.no_obstacles and args.camera:
        raise InputError("--camera and --no-obstacles exclude each other")
    check_frame_side(args.width, args.height)
    try:
        check_module_name(args.name)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    check_data_width(args.data_width)
    check_camera_file(args.camera, args.width, args.height)
    check_not_input(args.out, [args.camera])
    cfg = CONFIGS[args.config]
    require_hardware(cfg, "sensor")
    camera = None if args.no_obstacles else load_camera(args.camera, args.width, args.height)
    window = cfg.frames_needed + (0 if camera is None else ObstacleParams().temporal_frames)
    frames = window + 1 if args.tb_frames is None else args.tb_frames
    size = bench_size(args, cfg) if frames else None
    try:
        summary = package(args.out, cfg, args.width, args.height, args.data_width, camera,
                          args.reset, args.name, frames, size,
                          bench_vectors=testbench_vectors, progress=lambda m: print(m, flush=True))
    except ToolError as exc:
        raise InputError(str(exc)) from None
    except (ValueError, TypeError) as exc:
        raise InputError(str(exc)) from None
    except OSError as exc:
        raise InputError(f"cannot write {args.out}: {exc.strerror}") from None
    for f in summary["files"]:
        print(f)
    print(f"package: {len(summary['files'])} files, {summary['bytes']:,} bytes in {args.out}")
    for line in next_steps(args.out, summary, args.name):
        print(line)
    return 0
