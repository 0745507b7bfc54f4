"""Run a stage top on frames with a backend and compare with the golden model.

This is the backend-independent half of ``ridgeflow sim``: it builds the
stage (:func:`ridgeflow.hdl.flow.stage_tops.build_stage`), turns frames into the stage's
input words, runs a backend (``pysim`` or ``verilator``, both with the timing
model of :mod:`ridgeflow.sim.harness.pysim_backend`), and compares every output frame whose
window is full with the integer golden model, word for word.
"""

from __future__ import annotations

import time


from ridgeflow.hdl.flow.stage_tops import build_stage
from ridgeflow.sim.harness.backends import check_backend, run_frames
from ridgeflow.sim.harness.expected import compare_frames, expected_frames, stage_input_frames
from ridgeflow.sim.harness.stall import StallPattern

__all__ = ["run_stage", "expected_frames_from_sidecar"]


def run_stage(stage, frames, cfg, backend="pysim", stall=0.0, seed=0, vblank=10,
              vcd=None, sidecar=None, progress=None, max_size=None, store="onchip",
              **backend_options):
    """Simulate ``stage`` on ``frames`` (uint8 arrays); returns (result dict, outputs).

    ``store="external"`` (der, ofc) simulates the core without its frame store,
    fed by :func:`ridgeflow.golden.flow.frame_store.lockstep_words`.  ``progress``
    (``progress(outputs done, total)``) is called as the run goes, on either backend.
    """
    inputs, _ = stage_input_frames(stage, frames, cfg, store)
    h = max(f.shape[0] for f in inputs)
    w = max(f.shape[1] for f in inputs)
    mw, mh = max_size or (w, h)
    top = build_stage(stage, cfg, mw, mh, store)
    pattern = StallPattern(stall, stall, seed)
    check_backend(backend)
    backend_options["progress"] = progress
    if backend == "verilator":
        backend_options["name"] = f"ridgeflow_{stage}_{cfg.name}_{store}"
    params = None
    if vcd is not None:
        params = {"stage": stage, "config": cfg.name, "store": store, "stall": stall,
                  "seed": seed, "vblank": vblank, **(sidecar or {})}
    t0 = time.perf_counter()
    outs, stats = run_frames(backend, top, inputs, pattern, vblank=vblank, vcd=vcd,
                             params=params, **backend_options)
    wall = time.perf_counter() - t0
    got = dict(enumerate(outs))
    exp = expected_frames(stage, frames, cfg)
    mismatches, first = compare_frames(got, exp)
    if len(outs) != len(inputs):
        mismatches += 1
        first.insert(0, {"error": f"{len(outs)} output frames for {len(inputs)} input frames"})
    span = stats["last_in"] - stats["first_in"] + 1 - stats["blank_cycles"]
    result = {
        "stage": stage, "backend": backend, "config": cfg.name, "store": store,
        "input_frames": len(inputs), "frames": len(exp),
        "width": int(inputs[0].shape[1]), "height": int(inputs[0].shape[0]),
        "pixels": stats["pixels"], "cycles": stats["cycles"],
        "pixels_per_clock": stats["pixels"] / span if span > 0 else 0.0,
        "input_stall_cycles": stats["input_stall_cycles"],
        "mismatches": int(mismatches), "first_mismatches": first,
        "latency_clocks": stats["first_out"] - stats["first_in"],
        "latency_lines": round((stats["first_out"] - stats["first_in"]) / inputs[0].shape[1], 2),
        "stall": stall, "seed": seed, "vblank": vblank,
        "sim_cycles_per_s": stats.get("sim_cycles_per_s", stats["cycles"] / max(wall, 1e-9)),
        "build_seconds": stats.get("build_seconds"),
        "wall_seconds": round(wall, 3),
    }
    return result, got


def expected_frames_from_sidecar(sidecar: dict, input_dir):
    """Golden output frames of a recorded run, from its sidecar and its input frames."""
    from ridgeflow.golden.flow.config import get_config
    from ridgeflow.sim.sequences import crop_frames, load_frames
    cfg = get_config(sidecar["config"])
    frames, _ = load_frames(str(input_dir))
    a, b = sidecar.get("frames_slice", [None, None])
    frames = crop_frames(frames[a:b], sidecar.get("crop"))
    return expected_frames(sidecar["stage"], frames, cfg)
