"""``ridgeflow sim``: cycle simulation of a stage against the golden model.

Streams the frames through the stage's hardware (Amaranth's simulator, or
Verilator on the exported Verilog), with vertical blanking between frames and
optional random input gaps and output back-pressure, and compares every
output frame whose window is full with the integer golden model, bit for bit.
Exit status 1 on any mismatch.

``--stage sensor`` (``--backend verilator``) runs the whole sensor
(:class:`ridgeflow.hdl.sensor.top.SensorTop`) with its frame stores in the C++ AXI4
memory model (``--mem-latency``, ``--mem-outstanding``, ``--mem-stall``,
``--data-width``; see :mod:`ridgeflow.sim.harness.sensor_run`); it also fails (exit status 1)
when the sensor's status register reports a fault (a pipeline error, an AXI
error, a frame store out of step).

For the stages with flow output (``ofc``, ``flow``, ``sensor``), the JSON has
``clamped_share``, the largest share of pixels whose flow the core clamped in
any output frame (from the ``clamped`` bit of its words), and a warning comes on
stderr when it exceeds :data:`ridgeflow.sim.range_guard.CLAMPED_SHARE_LIMIT`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from tqdm import tqdm

from ridgeflow.hdl.flow.stage_tops import STAGES, startup_frames

from ridgeflow.sim.errors import InputError, output_dir, output_file
from ridgeflow.sim.harness.vcd_compare import sidecar_path
from ridgeflow.sim.flow_source import BACKEND_CHOICES, config_or_error
from ridgeflow.sim.flow_files import write_stage_outputs
from ridgeflow.sim.range_guard import RangeGuard
from ridgeflow.sim.sequences import (crop_frames, load_frames, parse_crop, parse_slice,
                                     resolve_sequence)
from ridgeflow.sim.cli.options import add_command, check_frame_side, check_range

__all__ = ["add_parser"]

#: Defaults of the sensor's memory options.
SENSOR_DEFAULTS = {"mem_latency": 32, "mem_outstanding": 8, "mem_stall": 0.0,
                   "data_width": 256}


def add_parser(sub):
    p = add_command(sub, "sim", __doc__, "cycle-simulate a stage, compare with golden", None)
    p.add_argument("sequence", help="frame directory, video, or a bundled name (yosemite)")
    p.add_argument("--stage", required=True, choices=(*STAGES, "sensor"),
                   help="der, ofc, flow: a stage top; sensor: the whole sensor with its "
                        "frame stores in a C++ AXI4 memory (--backend verilator)")
    p.add_argument("--backend", default="pysim", choices=BACKEND_CHOICES,
                   help="simulator: Amaranth's (pysim, small frames) or Verilator on the "
                        "exported Verilog (default pysim; the sensor needs verilator)")
    p.add_argument("--config", default="paper",
                   help="algorithm configuration (default paper)")
    p.add_argument("--crop", help="WxH[+X+Y] (centred without an offset)")
    p.add_argument("--frames", help="A:B, input frames by index (Python slice)")
    p.add_argument("--stall", type=float, default=0.0,
                   help="probability of an input gap and of output back-pressure per cycle")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the stall pattern (default 0)")
    p.add_argument("--vblank", type=int, default=10, help="blank lines between frames")
    p.add_argument("--store", default="onchip", choices=("onchip", "external"),
                   help="frame store: on-chip memory in the design, or (der, ofc) "
                        "outside it, modelled with numpy arrays by the harness")
    p.add_argument("--out", help="write the output frames here")
    p.add_argument("--vcd", help="write a waveform (VCD) here, with a JSON sidecar (sensor: "
                                 "the waveform only)")
    p.add_argument("--max-width", type=int, help="elaboration maximum (default: frame width)")
    p.add_argument("--max-height", type=int, help="elaboration maximum (default: frame height)")
    p.add_argument("--mem-latency", type=int, default=None,
                   help=f"sensor: memory read (and write response) latency in clocks "
                        f"(default {SENSOR_DEFAULTS['mem_latency']})")
    p.add_argument("--mem-outstanding", type=int, default=None,
                   help=f"sensor: outstanding read bursts the memory takes, and write "
                        f"bursts (default {SENSOR_DEFAULTS['mem_outstanding']})")
    p.add_argument("--mem-stall", type=float, default=None,
                   help="sensor: probability per cycle of each memory READY low and of a "
                        "new R beat / B response held back (default 0)")
    p.add_argument("--data-width", type=int, default=None,
                   help=f"sensor: AXI4 data width of the frame stores, 64, 128, 256 or 512 "
                        f"(default {SENSOR_DEFAULTS['data_width']})")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_sim)


def run_sim(args):
    from ridgeflow.sim.harness.stage_run import run_stage
    from ridgeflow.sim.toolchain.designs import require_hardware
    cfg = config_or_error(args.config)
    require_hardware(cfg, args.stage)
    a, b = parse_slice(args.frames)
    frames, names = load_frames(args.sequence)
    frames, names = frames[a:b], names[a:b]
    frames = crop_frames(frames, parse_crop(args.crop))
    if not 0.0 <= args.stall < 1.0:
        raise InputError(f"--stall must be in [0, 1), not {args.stall}")
    if args.store == "external" and args.stage == "flow":
        raise InputError("--store external applies to --stage der or ofc (the flow "
                       "stage keeps its derivative store inside)")
    if args.vblank < 0:
        raise InputError(f"--vblank must be >= 0, not {args.vblank}")
    check_range("--seed", args.seed, 0)
    check_range("--max-width", args.max_width, 1)
    check_range("--max-height", args.max_height, 1)
    inputs = [resolve_sequence(args.sequence)]
    if args.out:                       # before a long run, not after it
        output_dir(args.out, inputs=inputs)
    if args.vcd:
        output_file(args.vcd, "waveform", inputs)
        output_file(sidecar_path(args.vcd), "waveform's sidecar", inputs)
        output_file(Path(args.vcd).with_suffix(".gtkw"), "waveform's GTKWave file", inputs)
    mem_options = {k: getattr(args, k) for k in SENSOR_DEFAULTS}
    if args.stage == "sensor":
        return _run_sensor(args, cfg, frames, names, a, b, mem_options)
    given = [f"--{k.replace('_', '-')}" for k, v in mem_options.items() if v is not None]
    if given:
        raise InputError(f"{', '.join(given)} {'applies' if len(given) == 1 else 'apply'} "
                       f"to --stage sensor only")
    need = (startup_frames(args.stage, cfg) + 1
            + (cfg.derivative_window - 1 if args.stage == "ofc" else 0))
    if len(frames) < need:
        raise InputError(f"stage {args.stage} of {cfg.name!r} needs at least {need} frames "
                       f"for one output, got {len(frames)}")
    h, w = frames[0].shape
    _, _, max_size = _check_size(args, cfg, frames, flow=args.stage != "der")
    bar = _progress_bar(args, frames)

    def progress(done, total):
        # pysim reports every output pixel, Verilator about every 1 %: update in steps.
        if bar is not None and (done - bar.n >= 256 or done == total):
            _started(bar)
            bar.update(done - bar.n)

    sidecar = {"sequence": args.sequence, "crop": args.crop, "frames_slice": [a, b],
               "sizes": [[w, h]] * len(frames)}
    result, got = run_stage(args.stage, frames, cfg, args.backend, args.stall, args.seed,
                            args.vblank, vcd=args.vcd, sidecar=sidecar,
                            progress=progress, max_size=max_size, store=args.store)
    if bar is not None:
        bar.close()
    result["sequence"] = args.sequence
    result["crop"] = args.crop
    result["frames_slice"] = [a, b]
    if args.stage != "der":
        result.update(_range_guard(got, cfg, startup_frames(args.stage, cfg)))
    if args.out:
        result["written"] = [str(p) for p in write_stage_outputs(args.stage, got, names, cfg, args.out)]
    if args.vcd:
        result["vcd"] = args.vcd
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{args.stage} ({cfg.name}, {args.backend}): {result['frames']} frames, "
              f"{result['mismatches']} mismatches"
              + (f" (flow {result['flow_mismatches']}, mask {result['mask_mismatches']})"
                 if result.get("mask_mismatches") is not None else "")
              + f", {result['pixels_per_clock']:.3f} px/clock, "
              f"{result['input_stall_cycles']} input stall cycles, latency "
              f"{result['latency_clocks']} clocks ({result['latency_lines']} lines)")
    return 1 if result["mismatches"] else 0


def _range_guard(got, cfg, first):
    """The clamped share of the output frames ``got`` from frame ``first`` on (the start-up
    frames before it carry no flow); warns on stderr above the limit; the JSON keys."""
    guard = RangeGuard(cfg)
    for n, words in sorted(got.items()):
        if n >= first:
            guard.observe_words(words, cfg)
    guard.warn()
    return guard.report()


#: What the progress bar says until the first pixel comes out of a Verilator run.
BUILD_NOTE = "exporting and building the Verilator model (cached after the first run)"


def _progress_bar(args, frames):
    """The run's progress bar over the input pixels (None with --quiet); for Verilator it
    says that the model is being made until the simulation reports (see _started)."""
    if args.quiet:
        return None
    return tqdm(total=sum(f.size for f in frames), unit="px", desc=f"sim {args.stage}",
                file=sys.stderr, mininterval=0.5,
                postfix=BUILD_NOTE if args.backend == "verilator" else None)


def _started(bar):
    """The simulation reports progress: drop the build note, and time the rate (and the
    time left) from here, not from the start of the build."""
    if bar.postfix:
        bar.set_postfix_str("", refresh=False)
        bar.reset()


def _check_size(args, cfg, frames, flow=True):
    """(w, h, max size) of the frames; ``flow``: also the flow pipeline's minimum width."""
    h, w = frames[0].shape
    if flow:
        from ridgeflow.hdl.flow.ridge import min_width
        min_w = min_width(cfg)
        if w < min_w:
            raise InputError(f"frames {w} pixels wide are narrower than the flow pipeline's "
                           f"minimum width {min_w}")
    max_size = (args.max_width or w, args.max_height or h)
    if max_size[0] < w or max_size[1] < h:
        raise InputError(f"--max-width/--max-height {max_size[0]}x{max_size[1]} are smaller "
                       f"than the {w}x{h} frames")
    check_frame_side(*max_size, options=("the frame width (--max-width)",
                                         "the frame height (--max-height)"))
    return w, h, max_size


def _run_sensor(args, cfg, frames, names, a, b, mem_options):
    """``--stage sensor``: the whole sensor in Verilator with the C++ AXI4 memory."""
    from ridgeflow.sim.toolchain.export import ToolError
    from ridgeflow.sim.harness.sensor_run import check_sensor_parameters, run_sensor
    opts = {k: SENSOR_DEFAULTS[k] if v is None else v for k, v in mem_options.items()}
    if args.backend != "verilator":
        raise InputError("--stage sensor runs on --backend verilator only (its frame stores "
                       "live in the C++ AXI4 memory model)")
    if opts["mem_latency"] < 0:
        raise InputError(f"--mem-latency must be a non-negative integer (clocks), "
                       f"not {opts['mem_latency']}")
    if opts["mem_outstanding"] < 1:
        raise InputError(f"--mem-outstanding must be a positive integer (bursts), "
                       f"not {opts['mem_outstanding']}")
    if not 0.0 <= opts["mem_stall"] < 1.0:
        raise InputError(f"--mem-stall must be in [0, 1), not {opts['mem_stall']}")
    if opts["data_width"] not in (64, 128, 256, 512):
        raise InputError(f"--data-width must be 64, 128, 256 or 512, not {opts['data_width']}")
    try:
        check_sensor_parameters(**opts)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    need = startup_frames("flow", cfg) + 1
    if len(frames) < need:
        raise InputError(f"stage sensor of {cfg.name!r} needs at least {need} frames "
                       f"for one output, got {len(frames)}")
    _, _, max_size = _check_size(args, cfg, frames)
    bar = _progress_bar(args, frames)

    def progress(done, total):
        if bar is not None:
            _started(bar)
            bar.update(done - bar.n)

    try:
        result, got, _ = run_sensor(frames, cfg, stall=args.stall, seed=args.seed,
                                    vblank=args.vblank, max_size=max_size, vcd=args.vcd,
                                    progress=progress, **opts)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    except ToolError as exc:
        raise InputError(str(exc)) from None
    except TimeoutError as exc:
        raise InputError(f"the sensor did not finish: {exc}") from None
    finally:
        if bar is not None:
            bar.close()
    result["sequence"] = args.sequence
    result["crop"] = args.crop
    result["frames_slice"] = [a, b]
    result.update(_range_guard(got, cfg, cfg.frames_needed - 1))
    if args.out:
        result["written"] = [str(p) for p in write_stage_outputs("flow", got, names, cfg, args.out)]
    if args.json:
        print(json.dumps(result))
    else:
        print(f"sensor ({cfg.name}, verilator, {result['data_width']}-bit AXI, read latency "
              f"{result['mem_latency']}, {result['mem_outstanding']} outstanding): "
              f"{result['input_frames']} input frames: {result['flow_frames']} flow frames "
              f"(+{result['startup_frames']} start-up), "
              f"{result['mismatches']} mismatches"
              + (f" (flow {result['flow_mismatches']}, mask {result['mask_mismatches']})"
                 if result["mask_mismatches"] is not None else "")
              + f", {result['pixels_per_clock']:.3f} px/clock, "
              f"{result['input_stall_cycles']} input stall cycles, latency "
              f"{result['latency_clocks']} clocks ({result['latency_lines']} lines), "
              f"R {result['mem_r_busy']:.0%} busy"
              + (f", status: {', '.join(result['status_flags'])}"
                 if result["status_flags"] else ""))
    return 1 if result["mismatches"] or result["errors"] else 0
