"""``ridgeflow package``: the sensor as a drop-in IP (Vivado, IP-XACT, FuseSoC, C).

Writes into ``--out`` the sensor's Verilog (external frame stores on an AXI4 master,
``aclk`` / ``aresetn`` by default, Vivado interface attributes on every port), an
IEEE 1685-2014 ``component.xml`` (bus interfaces, the register memory map, the
generation parameters, the file sets), a FuseSoC core ``ridgeflow_sensor.core``
(targets ``lint``, ``sim``, ``synth``), its self-checking test bench with a short
golden stream (``tb/``: a ready-made ground-vehicle scene at the core's frame size,
``--tb-frames`` frames, expected outputs from the golden models), the C header of the
registers and the C driver (``sw/``) and the register map as HTML
(``doc/registers/index.html``); then parses ``component.xml`` back and checks its
ports, interfaces and registers against the design.  See
:mod:`ridgeflow.sim.toolchain.package` and docs/ip.md.

The bench simulates every pixel: keep it to small cores (``--width 32 --height 24``
takes a minute or two in Icarus); ``--tb-frames 0`` writes no bench and no ``sim``
target (what a 640x480 core for a real system wants).
"""

from __future__ import annotations

from pathlib import Path

from ridgeflow.sim.errors import InputError
from ridgeflow.sim.cli.options import add_command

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
    p.add_argument("--tb-frames", type=int, default=None,
                   help="frames of the test bench's golden stream (default: the obstacle "
                        "mask's window + 1, or the flow's + 1 without obstacles; 0: no "
                        "bench, no sim target)")
    p.set_defaults(func=run_package)
    return p


def run_package(args):
    from ridgeflow.golden.flow.config import CONFIGS
    from ridgeflow.golden.obstacle.model import ObstacleParams
    from ridgeflow.sim.toolchain.designs import load_camera, require_hardware
    from ridgeflow.sim.toolchain.export import ToolError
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
    cfg = CONFIGS[args.config]
    require_hardware(cfg, "sensor")
    camera = None if args.no_obstacles else load_camera(args.camera, args.width, args.height)
    window = cfg.frames_needed + (0 if camera is None else ObstacleParams().temporal_frames)
    frames = window + 1 if args.tb_frames is None else args.tb_frames
    vectors = None
    try:
        if frames:
            from ridgeflow.sim.harness.testbench_vectors import testbench_vectors
            print(f"package: golden stream of {frames} frames of {args.width}x{args.height} "
                  f"for the test bench ...", flush=True)
            vectors = testbench_vectors(cfg, args.width, args.height, camera, frames)
        summary = package(args.out, cfg, args.width, args.height, args.data_width, camera,
                          args.reset, args.name, vectors,
                          progress=lambda m: print(m, flush=True))
    except ToolError as exc:
        raise InputError(str(exc)) from None
    except (ValueError, TypeError) as exc:
        raise InputError(str(exc)) from None
    except OSError as exc:
        raise InputError(f"cannot write {args.out}: {exc.strerror}") from None
    for f in summary["files"]:
        print(f)
    return 0
