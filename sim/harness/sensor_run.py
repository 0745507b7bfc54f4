# amaranth: UnusedElaboratable=no
"""The whole sensor in Verilator: camera frames in, flow out, frame stores in a C++ memory.

:func:`run_sensor` exports :class:`ridgeflow.hdl.sensor.top.SensorTop` with the external
frame stores (:class:`ridgeflow.hdl.memory.axi_frame_store.ExternalFrameStores`, one AXI4 master,
``data_width`` bits), builds it with the testbench ``sim/harness/verilator/sensor_harness.cpp``
(cached like every model of :mod:`ridgeflow.sim.harness.verilator_backend`), streams the frames into
``s_axis_video_*``, serves ``m_axi_*`` from ``ridgeflow::AxiMemory``
(``sim/harness/verilator/axi_memory.h``: read latency, outstanding bursts, optional random
stalls, the 4 KB boundary rule and the other protocol checks) and collects
``m_axis_flow_*`` (and ``m_axis_mask_*`` when the exported top has it).  The video
side has the timing model of the other stages (:mod:`ridgeflow.sim.harness.pysim_backend`: vertical
blanking of ``vblank`` lines, the seeded stall pattern of :mod:`ridgeflow.sim.harness.stall` for input
gaps and output back-pressure).

The registers keep their reset values (the frame size resets to the elaboration
maxima), except that the harness writes ``frame_size`` over AXI4-Lite before the
first pixel when the frames are smaller than the maxima (only without the
obstacle pipeline, which is calibrated for one frame size); after the run it
reads ``status``, the frame counters, the ego-motion registers and
``flow_clamped`` back.  ``flow_clamped`` (the clamped pixels of the last flow
frame) must equal the integer model's count for the last frame
(:attr:`ridgeflow.golden.flow.model.FlowStages.clamped_count`, the ``clamped``
bits of its expected words; result keys
``flow_clamped_expected``, ``register_mismatches``, counted in ``mismatches``).

Every output frame is compared with the golden integer models
(:func:`ridgeflow.sim.harness.expected.sensor_expected_words`, as
``tests/hdl/sensor/test_core.py`` checks the sensor; no damaged input frames here):
flow frame ``k`` (one per input frame) is the flow of input frames ``k -
frames_needed + 1 .. k``, bit for bit; the start-up frames before it must have
``valid`` = 0 at every pixel, whatever their ``u``, ``v`` (they come from
never-written memory).  When the exported top has the mask stream
(``m_axis_mask_*``, detected from its ports when the model is built), every mask
frame is compared too (obstacle and valid bits), with the camera of the
export's header and the default obstacle parameters.  ``mismatches`` counts
both (``flow_mismatches``, ``mask_mismatches``).

Frame counts: ``input_frames`` (camera frames streamed in: the length of every
per-frame list, ``frame_pixels_per_clock`` among them) = ``flow_frames`` (output flow
frames with flow, compared bit for bit; ``frames`` is the same count, the key of
:func:`ridgeflow.sim.harness.stage_run.run_stage`) + ``startup_frames`` (output flow
frames before the first with flow: ``valid`` 0 everywhere); ``mask_frames`` (mask
frames received, one per input frame), ``mask_valid_frames`` (those with a valid
pixel).  Every aggregate summarises the list beside it, all of its entries:
``min_frame_pixels_per_clock`` is the smallest entry of ``frame_pixels_per_clock``
(the first frame's included, which waits for the memory's first reads).

Statistics (the keys of :func:`ridgeflow.sim.harness.stage_run.run_stage`, same meaning): ``cycles``
(to the last flow output), ``pixels`` (accepted input pixels),
``pixels_per_clock`` = ``pixels`` / (``last_in - first_in + 1 - blank_cycles``),
the accepted pixels per clock over the frames' streaming period (first to last
accepted pixel, without the vertical blanking the source inserted, with its input
gaps), ``input_stall_cycles`` (cycles with ``tvalid`` high and ``tready`` low),
``latency_clocks`` (first output - first input); and the memory's: ``data_width``,
``mem_latency`` (read; writes get the same), ``mem_outstanding`` (read and write
bursts each), ``mem_stall``, ``burst_beats``, ``prefetch_bursts``, ``mem_bytes``,
``mem_ar`` / ``mem_aw`` (bursts), ``mem_r_beats`` / ``mem_w_beats``,
``mem_max_reads`` / ``mem_max_writes`` (outstanding bursts seen), ``mem_r_busy``
(R beats per memory cycle), ``mem_cycles`` (the memory's cycles: the run, the mask
drain and the register read-back).
"""

from __future__ import annotations

import dataclasses
import fcntl
import hashlib
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from ridgeflow.sim.harness.cache_dir import cache_dir
from ridgeflow.sim.harness.expected import (compare_sensor_frames, compare_sensor_masks,
                                            decode_clamped, sensor_expected_words)
from ridgeflow.sim.harness.verilator_backend import (Harness, build_model, frames_from_words,
                                                    require_data_width, require_ports,
                                                    run_model, _pattern_args)

__all__ = ["SENSOR_HARNESS", "DATA_WIDTHS", "run_sensor", "sensor_verilog_file",
           "MASK_PORTS", "FATAL_FLAGS", "SIGNED_REGISTERS", "check_sensor_parameters",
           "frame_counts"]

#: AXI4 data widths of the external frame stores.
DATA_WIDTHS = (64, 128, 256, 512)
#: ``m_axis_mask_tdata``: bit 0 obstacle, bit 1 valid.
MASK_PORTS = ("m_axis_mask_tdata", "m_axis_mask_tuser", "m_axis_mask_tlast",
              "m_axis_mask_tvalid", "m_axis_mask_tready")
#: The installed ``ridgeflow`` package (``ridgeflow/hdl``, ``ridgeflow/golden``, ...).
_ROOT = Path(__file__).resolve().parents[2]
_EXPORT_VERSION = 1


def _check_sensor_ports(ports, name):
    require_ports(ports, {
        "clk": "input", "rst": "input",
        "s_axis_video_tdata": "input", "s_axis_video_tuser": "input",
        "s_axis_video_tlast": "input", "s_axis_video_tvalid": "input",
        "s_axis_video_tready": "output",
        "m_axis_flow_tdata": "output", "m_axis_flow_tuser": "output",
        "m_axis_flow_tlast": "output", "m_axis_flow_tvalid": "output",
        "m_axis_flow_tready": "input",
        "m_axi_arvalid": "output", "m_axi_rdata": "input", "m_axi_wdata": "output",
        "s_axi_ctrl_awvalid": "input", "s_axi_ctrl_rdata": "output"},
        name, "ridgeflow.sim.toolchain.export_sensor.export_sensor, store='external'")
    require_data_width(ports, ("m_axis_flow_tdata",), name, "sensor harness")
    if ports["m_axi_rdata"][1] not in DATA_WIDTHS:
        raise ValueError(f"m_axi_rdata of {name} is {ports['m_axi_rdata'][1]} bits wide, not "
                         f"one of {', '.join(map(str, DATA_WIDTHS))}")
    mask = [p for p in MASK_PORTS if p in ports]
    if mask and len(mask) != len(MASK_PORTS):
        missing = [p for p in MASK_PORTS if p not in ports]
        raise ValueError(f"module {name} has a partial mask stream: no {', '.join(missing)}")
    for p in mask:
        d = "input" if p.endswith("tready") else "output"
        if ports[p][0] != d:
            raise ValueError(f"port {p} of {name} is an {ports[p][0]}, not an {d}")
    if mask:
        require_data_width(ports, ("m_axis_mask_tdata",), name, "sensor harness")


def _sensor_defines(ports):
    return {"RF_HAS_MASK": int(all(p in ports for p in MASK_PORTS)),
            "RF_AXI_DATA_BYTES": ports["m_axi_rdata"][1] // 8}


#: The whole-sensor testbench (``sensor_harness.cpp``, with the C++ AXI4 memory).
SENSOR_HARNESS = Harness("sensor_harness.cpp", _check_sensor_ports, _sensor_defines)


def _export_sources() -> list[Path]:
    """Every source the sensor's Verilog comes from: all of ``hdl`` and ``golden`` (any
    depth) and the exporter."""
    import ridgeflow.golden
    import ridgeflow.hdl
    from ridgeflow.sim.toolchain import export_sensor
    files = []
    for pkg in (ridgeflow.hdl, ridgeflow.golden):
        files += sorted(f for f in Path(pkg.__file__).resolve().parent.rglob("*") if f.suffix in (".py", ".rdl"))
    return files + [Path(export_sensor.__file__).resolve()]


def _export_key(config_name, max_width, max_height, data_width):
    """Hash of the parameters and of every source the sensor's Verilog comes from."""
    import amaranth
    h = hashlib.sha256()
    h.update(repr((_EXPORT_VERSION, config_name, max_width, max_height, data_width,
                   amaranth.__version__)).encode())
    for p in _export_sources():
        h.update(p.relative_to(_ROOT).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def sensor_verilog_file(cfg, max_width, max_height, data_width=256,
                        build_dir=None):
    """``(path, module name)`` of the sensor's Verilog (external stores), exported once.

    Cached in ``build_dir/src`` (default: the Verilator cache,
    :func:`~ridgeflow.sim.harness.cache_dir.cache_dir` ``("verilator")``) under a hash of the parameters and of the sources
    (``hdl/*.py``, ``golden/*.py``, ``sim/toolchain/export_sensor.py``): exporting the sensor
    takes seconds, the file is reused by every run of the same design.
    """
    from ridgeflow.sim.toolchain.export_sensor import export_sensor
    name = f"ridgeflow_sensor_{cfg.name}_{max_width}x{max_height}_d{data_width}"
    src_dir = (cache_dir("verilator") if build_dir is None else Path(build_dir)) / "src"
    src_dir.mkdir(parents=True, exist_ok=True)
    path = src_dir / f"{name}-{_export_key(cfg.name, max_width, max_height, data_width)}.v"
    if path.exists():
        return path, name
    with open(src_dir / f"{path.stem}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not path.exists():
                with tempfile.TemporaryDirectory(dir=src_dir) as tmp:
                    written = export_sensor(name, tmp, cfg, max_width, max_height,
                                            store="external", data_width=data_width)
                    os.replace(written[0], path)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return path, name


def check_sensor_parameters(data_width, mem_latency, mem_outstanding, mem_stall):
    """Raise :class:`ValueError` (exact messages) for parameters the run cannot take."""
    if data_width not in DATA_WIDTHS:
        raise ValueError(f"data_width must be 64, 128, 256 or 512, not {data_width!r}")
    if not isinstance(mem_latency, int) or isinstance(mem_latency, bool) \
            or not 0 <= mem_latency <= 1_000_000:
        raise ValueError(f"mem_latency must be an integer in [0, 1000000] clocks, "
                         f"not {mem_latency!r}")
    if not isinstance(mem_outstanding, int) or isinstance(mem_outstanding, bool) \
            or not 1 <= mem_outstanding <= 1024:
        raise ValueError(f"mem_outstanding must be an integer in [1, 1024] bursts, "
                         f"not {mem_outstanding!r}")
    if not 0.0 <= mem_stall < 1.0:
        raise ValueError(f"mem_stall must be in [0, 1), not {mem_stall!r}")


def _camera_of(verilog):
    """The camera in the export's ``ridgeflow-meta`` header (None when it has none)."""
    from ridgeflow.golden.obstacle.model import Camera
    from ridgeflow.sim.toolchain.export import read_meta
    try:
        meta = read_meta(Path(verilog))
    except ValueError:
        return None
    return Camera.from_dict(meta["camera"]) if meta.get("camera") else None


def _status_flags(value):
    from ridgeflow.hdl.sensor.core import STATUS_BITS
    if value is None:
        return None
    return [n for i, n in enumerate(STATUS_BITS) if value >> i & 1]


#: Status flags that mean a fault (not a slow memory): the run fails with them.
FATAL_FLAGS = ("flow_error", "store_axi_error", "store_sync_error", "obstacle_error")
#: Registers read back as signed numbers.
SIGNED_REGISTERS = ("yaw", "translation")


def frame_counts(expected, frame_first_in, frame_last_in, frame_pixels) -> dict:
    """The frame counts and per-frame rates of a run (see the module docstring).

    ``expected``: ``{output frame: golden flow or None}`` (None: a start-up frame);
    ``frame_first_in``, ``frame_last_in``: per input frame, the cycles of its first and
    last accepted pixel (None: none accepted); ``frame_pixels``: pixels per input frame.
    """
    ppc = [round(n / (b - a + 1), 4) if a is not None else 0.0
           for n, a, b in zip(frame_pixels, frame_first_in, frame_last_in)]
    flow = sum(e is not None for e in expected.values())
    return {"input_frames": len(frame_pixels), "frames": flow, "flow_frames": flow,
            "startup_frames": sum(e is None for e in expected.values()),
            "frame_pixels_per_clock": ppc,
            "min_frame_pixels_per_clock": min(ppc) if ppc else 0.0}


def run_sensor(frames, cfg, *, data_width=256, mem_latency=32, mem_outstanding=8,
               mem_stall=0.0, mem_seed=1, stall=0.0, seed=0, vblank=10, max_size=None,
               build_dir=None, progress=None, timeout_factor=20, vcd=None,
               reset_cycles=2, mask_drain=None):
    """Run the sensor on ``frames`` in Verilator; compare with the golden model.

    Parameters
    ----------
    frames : list of (H, W) uint8 arrays
        Camera frames, all of one size.
    cfg : ridgeflow.golden.flow.config.FlowConfig
    data_width : int
        AXI4 data width of the frame stores: 64, 128, 256 or 512.
    mem_latency : int
        Read latency of the memory in clocks (the write response comes as late).
    mem_outstanding : int
        Outstanding read bursts the memory takes (and, separately, write bursts).
    mem_stall : float
        Probability of each memory READY low and of each new R beat / B response
        held back, per cycle (seeded by ``mem_seed``).
    stall, seed : float, int
        Input gaps and output back-pressure (:class:`ridgeflow.sim.harness.stall.StallPattern`).
    vblank : int
        Lines of vertical blanking after each frame.
    max_size : (int, int) or None
        Elaboration maxima (default: the frame size); the harness writes the
        ``frame_size`` register when the frames are smaller (not with the
        obstacle pipeline, which takes frames of the maxima only).
    build_dir : path or None
        Model and Verilog cache (default: ``$RIDGEFLOW_CACHE_DIR/verilator``, else
        ``build/verilator``; :mod:`ridgeflow.sim.harness.cache_dir`).
    progress : callable or None
        ``progress(outputs done, total)``, called as the run goes.
    timeout_factor : int
        The run fails after ``timeout_factor`` cycles per pixel (+ 100000).
    vcd : path or None
        Write a waveform here (the model's trace build; no sidecar).
    reset_cycles : int
    mask_drain : int or None
        With a mask stream: cycles without a mask transfer after which the run
        stops waiting for the mask (default: two frames' worth + 10000).

    Returns
    -------
    result : dict
        The keys of :func:`ridgeflow.sim.harness.stage_run.run_stage` and the memory's (see the
        module docstring), ``registers`` (read back after the run),
        ``status_flags``, ``errors`` (the fatal ones), mask counts.
    outputs : dict
        ``{output frame: (H, W) uint64 flow words}``.
    masks : list
        Mask frames ((H', W') uint64 words) when the top has a mask stream.
    """
    from ridgeflow.hdl.sensor.core import sensor_stores
    check_sensor_parameters(data_width, mem_latency, mem_outstanding, mem_stall)
    if not frames:
        raise ValueError("no frames to run")
    h, w = frames[0].shape
    if any(f.shape != (h, w) for f in frames):
        raise ValueError("the sensor harness needs frames of one size")
    mw, mh = max_size or (w, h)
    if mw < w or mh < h:
        raise ValueError(f"the maxima {mw}x{mh} are smaller than the {w}x{h} frames")
    t0 = time.perf_counter()
    verilog, name = sensor_verilog_file(cfg, mw, mh, data_width, build_dir)
    t_build = time.perf_counter()
    model = build_model(verilog, name, build_dir, trace=vcd is not None,
                        harness=SENSOR_HARNESS)
    build_seconds = 0.0 if model.cached else time.perf_counter() - t_build
    has_mask = bool(SENSOR_HARNESS.defines(model.ports)["RF_HAS_MASK"])
    camera = _camera_of(verilog) if has_mask else None
    if has_mask and (w, h) != (mw, mh):
        raise ValueError(f"the sensor with the obstacle pipeline takes frames of the size it "
                         f"is calibrated for, {mw}x{mh}, not {w}x{h}")
    stores = sensor_stores(cfg, mw, mh, data_width, obstacles=has_mask, elaborate=False)
    from ridgeflow.sim.harness.stall import StallPattern
    pattern = StallPattern(stall, stall, seed)
    drain = mask_drain if mask_drain is not None else 2 * w * h + 10000

    options = ["--vblank", str(int(vblank)), *_pattern_args(pattern),
               "--reset-cycles", str(int(reset_cycles)),
               "--mem-bytes", str(stores.memory_bytes), "--mem-latency", str(mem_latency),
               "--mem-outstanding", str(mem_outstanding), "--mem-stall", float(mem_stall).hex(),
               "--mem-seed", str(int(mem_seed)), "--drain", str(int(drain))]
    if (w, h) != (mw, mh):
        options += ["--frame-size", str(w), str(h)]
    raw, streams = run_model(model, [np.asarray(f, np.uint64) for f in frames], options,
                             data_mask=0xFF, timeout_factor=timeout_factor, progress=progress,
                             vcd=vcd, streams=("--out", "--mask-out"))
    flow, mask = streams["--out"], streams["--mask-out"]
    outs = frames_from_words(flow[:, 0], flow[:, 1], 40)
    masks = frames_from_words(mask[:, 0], mask[:, 1], 8) if raw["has_mask"] else []
    wall = time.perf_counter() - t0

    got = dict(enumerate(outs))
    items = sensor_expected_words(frames, [False] * len(frames), cfg, camera)
    exp = {k: it["flow"] for k, it in enumerate(items)}
    exp_masks = None if camera is None else {
        k: (it["mask"], it["mask_pixel_valid"]) for k, it in enumerate(items)}
    flow_mismatches, first = compare_sensor_frames(got, exp)
    mask_mismatches = None
    if exp_masks is not None:
        mask_mismatches, mask_first = compare_sensor_masks(masks, exp_masks)
        first = (first + mask_first)[:10]
    regs = {k: (v - (1 << 32) if k in SIGNED_REGISTERS and v is not None and v >> 31 else v)
            for k, v in raw["registers"].items()}
    last = items[-1]["flow"] if items else None          # the last flow frame's words
    clamped_expected = None if last is None else int(decode_clamped(last, cfg).sum())
    register_mismatches = int(clamped_expected is not None
                              and regs.get("flow_clamped") != clamped_expected)
    if register_mismatches:
        first = [{"register": "flow_clamped", "got": regs.get("flow_clamped"),
                  "expected": clamped_expected}] + first[:9]
    mismatches = flow_mismatches + (mask_mismatches or 0) + register_mismatches
    span = raw["last_in"] - raw["first_in"] + 1 - raw["blank_cycles"] \
        if raw["first_in"] is not None else 0
    flags = _status_flags(regs.get("status"))
    mem = raw["mem"]
    latency = raw["first_out"] - raw["first_in"] if raw["first_out"] is not None else None
    result = {
        "stage": "sensor", "backend": "verilator", "config": cfg.name, "store": "external",
        **frame_counts(exp, raw["frame_first_in"], raw["frame_last_in"],
                       [int(f.size) for f in frames]),
        "width": int(w), "height": int(h), "max_width": mw, "max_height": mh,
        "pixels": raw["pixels"], "cycles": raw["cycles"],
        "pixels_per_clock": raw["pixels"] / span if span > 0 else 0.0,
        "input_stall_cycles": raw["input_stall_cycles"],
        "output_hold_cycles": raw["output_hold_cycles"],
        "mismatches": mismatches, "first_mismatches": first,
        "flow_mismatches": flow_mismatches, "mask_mismatches": mask_mismatches,
        "register_mismatches": register_mismatches, "flow_clamped_expected": clamped_expected,
        "latency_clocks": latency,
        "latency_lines": round(latency / w, 2) if latency is not None else None,
        "stall": stall, "seed": seed, "vblank": vblank,
        "data_width": data_width, "mem_latency": mem_latency, "mem_write_latency": mem_latency,
        "mem_outstanding": mem_outstanding, "mem_stall": mem_stall, "mem_seed": mem_seed,
        "burst_beats": stores.burst_beats, "prefetch_bursts": stores.prefetch_bursts,
        "write_bursts": stores.write_bursts, "mem_bytes": stores.memory_bytes,
        "mem_cycles": mem["cycles"], "mem_ar": mem["ar"], "mem_aw": mem["aw"],
        "mem_r_beats": mem["r_beats"], "mem_w_beats": mem["w_beats"],
        "mem_max_reads": mem["max_reads"], "mem_max_writes": mem["max_writes"],
        "mem_r_busy": round(mem["r_beats"] / mem["cycles"], 4) if mem["cycles"] else 0.0,
        "registers": regs, "status_flags": flags,
        "errors": [f for f in (flags or []) if f in FATAL_FLAGS],
        "has_mask": bool(raw["has_mask"]), "mask_outputs": raw["mask_outputs"],
        "mask_frames": len(masks), "drain_cycles": raw["drain_cycles"],
        "setup_cycles": raw["setup_cycles"], "reset_cycles": raw["reset_cycles"],
        "sim_cycles_per_s": raw["sim_cycles_per_s"], "sim_seconds": raw["sim_seconds"],
        "sim_cpu_seconds": raw["sim_cpu_seconds"],
        "build_seconds": build_seconds, "build_cached": model.cached,
        "model_dir": str(model.directory), "wall_seconds": round(wall, 3),
    }
    if has_mask:
        result["mask_valid_frames"] = int(sum(bool(((m >> 1) & 1).any()) for m in masks))
        result["mask_valid_pixels"] = int(sum(int(((m >> 1) & 1).sum()) for m in masks))
        result["mask_obstacle_pixels"] = int(sum(int((m & (m >> 1) & 1).sum()) for m in masks))
        result["camera"] = None if camera is None else dataclasses.asdict(camera)
    if vcd is not None:
        result["vcd"] = str(vcd)
    return result, got, masks
