"""Scoring a flow source against ground truth, as ``ridgeflow eval`` does.

``ridgeflow eval yosemite`` follows the published protocol: the frames the
configuration needs centred on yos9 (yos6..yos12 for ``paper``), sky and an
8-pixel border excluded, every remaining pixel scored (100 % density).
"""

from __future__ import annotations

import time

from ridgeflow.golden.io.flo import read_flo
from ridgeflow.golden.io.images import list_frames
from ridgeflow.golden.flow.metrics import score, yosemite_mask

from ridgeflow.sim.errors import InputError, read_error
from ridgeflow.sim.flow_source import config_or_error, flow_fields
from ridgeflow.sim.range_guard import RangeGuard
from ridgeflow.sim.sequences import BUNDLED, load_frames, resolve_sequence

__all__ = ["evaluate"]


def evaluate(sequence, gt_path=None, at=None, border=None, sky=False,
             model="fixed", config="paper", backend="pysim", **options) -> dict:
    """Score one flow field; returns the JSON result as a dict."""
    cfg = config_or_error(config)
    bundled = BUNDLED.get(sequence, {})
    gt_path = gt_path or bundled.get("gt")
    at = at or bundled.get("at")
    if border is None:
        border = bundled.get("border", 8)
    sky = sky or bundled.get("sky", False)
    if gt_path is None or at is None:
        if sequence in BUNDLED:
            raise InputError(f"the bundled {sequence} has no ground truth: give --gt FILE.flo "
                             f"and --at FRAME")
        raise InputError(f"--gt FILE.flo and --at FRAME are required for {sequence} (only the "
                         f"bundled yosemite has its ground truth built in)")
    if border < 0:
        raise InputError(f"--border must be >= 0, not {border}")
    directory = resolve_sequence(sequence)
    if not directory.is_dir():
        raise InputError(f"no such frame directory: {directory}")
    names = [p.name for p in list_frames(directory)]
    if at not in names:
        raise InputError(f"frame {at!r} is not among the {len(names)} frames of {directory}")
    i = names.index(at)
    half = cfg.frames_needed // 2
    if i - half < 0 or i + half >= len(names):
        raise InputError(f"configuration {cfg.name!r} needs {half} frames on each side of "
                       f"{at}; {directory} has {i} before and {len(names) - 1 - i} after")
    frames, used = load_frames(str(directory), i - half, i + half + 1)
    try:
        gt = read_flo(gt_path)
    except (ValueError, OSError) as exc:
        raise read_error(gt_path, exc, "ground truth") from None
    h, w = frames[0].shape
    if gt.shape[:2] != (h, w):
        raise InputError(f"ground truth {gt_path} is {gt.shape[1]}x{gt.shape[0]} but the "
                       f"frames are {w}x{h}")
    t0 = time.perf_counter()
    guard = RangeGuard(cfg)
    outputs = list(flow_fields(frames, cfg, model, backend, guard=guard, **options))
    seconds = time.perf_counter() - t0
    assert len(outputs) == 1 and outputs[0][0] == half, "one centred output expected"
    _, flow, valid = outputs[0]
    try:
        result = score(flow, gt, valid=valid, mask=yosemite_mask(gt) if sky else None,
                       border=border)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    result.update({
        "model": model, "config": cfg.name,
        "backend": backend if model == "hdl" else None,
        "sequence": sequence, "frame": at, "frames_used": used,
        "border": border, "sky_excluded": sky, "seconds": round(seconds, 3),
        **guard.report(),
    })
    guard.warn()
    return result
