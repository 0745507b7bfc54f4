"""Flow fields of a sequence written as .flo files and colour PNGs (``ridgeflow flow``, ``sim --out``)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ridgeflow.golden.io.atomic import atomic_write
from ridgeflow.golden.io.flo import write_flo
from ridgeflow.golden.io.flowcolor import flow_to_rgb
from ridgeflow.golden.io.images import save_rgb_png
from ridgeflow.hdl.flow.stage_tops import output_centre_offset, startup_frames

from ridgeflow.sim.errors import InputError, check_not_input, output_dir
from ridgeflow.sim.flow_source import config_or_error, flow_fields
from ridgeflow.sim.range_guard import RangeGuard
from ridgeflow.sim.sequences import load_frames, resolve_sequence

__all__ = ["write_flows", "write_stage_outputs", "check_max_flow", "min_flow_size",
           "check_flow_size"]


def check_max_flow(max_flow):
    """``max_flow`` (the colour wheel's full saturation, px/frame) or an
    :class:`InputError`: a positive finite number, or None (per frame)."""
    if max_flow is not None and not (math.isfinite(max_flow) and max_flow > 0):
        raise InputError(f"--max-flow must be a positive number of pixels per frame, "
                         f"not {max_flow:g}")


def min_flow_size(cfg, model="fixed") -> tuple[int, int]:
    """``(width, height)``: the smallest frames with a full flow window somewhere, i.e.
    one valid output pixel: ``2 * cfg.border + 1`` both ways; with ``model="hdl"`` the
    width at least the hardware's row loop's minimum
    (:func:`ridgeflow.hdl.flow.ridge.min_width`)."""
    side = 2 * cfg.border + 1
    width = side
    if model == "hdl":
        from ridgeflow.hdl.flow.ridge import min_width
        width = max(width, min_width(cfg))
    return width, side


def check_flow_size(frames, cfg, model="fixed", what="the frames"):
    """:class:`InputError` when the frames are smaller than :func:`min_flow_size`, or,
    for ``model="hdl"``, larger than the hardware's line buffers take
    (:data:`ridgeflow.hdl.stream.line_buffer.MAX_WIDTH_LIMIT` a side)."""
    h, w = frames[0].shape
    mw, mh = min_flow_size(cfg, model)
    if w < mw or h < mh:
        raise InputError(f"{what} are {w}x{h}, smaller than the {mw}x{mh} that the flow "
                         f"core's window needs (configuration {cfg.name})")
    if model == "hdl":
        from ridgeflow.hdl.stream.line_buffer import MAX_WIDTH_LIMIT
        if max(w, h) > MAX_WIDTH_LIMIT:
            raise InputError(f"{what} are {w}x{h}: the hardware takes at most "
                             f"{MAX_WIDTH_LIMIT} pixels a side (its line buffers' depth)")


def write_flows(sequence, out, model="fixed", config="paper", backend="pysim",
                max_flow=None, invalid_black=False, quiet=False, **options) -> list[Path]:
    """The flow fields of ``sequence`` written to ``out`` as ``<frame>.flo`` and
    ``<frame>.png``; every argument is checked, and ``out`` refused when it is, holds
    or lies inside the input (:func:`ridgeflow.sim.errors.check_not_input`), before the
    first flow field is computed."""
    cfg = config_or_error(config)
    check_max_flow(max_flow)
    inputs = [resolve_sequence(sequence)]
    check_not_input(out, inputs)
    frames, names = load_frames(sequence)
    check_flow_size(frames, cfg, model)
    guard = RangeGuard(cfg)
    fields = flow_fields(frames, cfg, model, backend, guard=guard, **options)
    out = output_dir(out, inputs=inputs)
    n_out = max(0, len(frames) - cfg.frames_needed + 1)
    written = []
    bar = tqdm(total=n_out, unit="frame", desc="flow", disable=quiet or n_out < 2,
               file=sys.stderr)
    for centre, flow, valid in fields:
        stem = Path(names[centre]).stem
        write_flo(out / f"{stem}.flo", flow)
        shown = flow.copy()
        if invalid_black:
            shown[~valid] = np.nan
        save_rgb_png(out / f"{stem}.png", flow_to_rgb(shown, max_flow))
        written += [out / f"{stem}.flo", out / f"{stem}.png"]
        bar.update(1)
    bar.close()
    guard.warn()
    return written


def write_stage_outputs(stage, got, names, cfg, out):
    from ridgeflow.golden.io.flo import write_flo
    from ridgeflow.golden.io.flowcolor import flow_to_rgb
    from ridgeflow.golden.io.images import save_grey_png, save_rgb_png
    from ridgeflow.hdl.flow.derivatives import derivative_bits, derivative_layout
    from ridgeflow.sim.payload_codec import unpack
    from ridgeflow.sim.harness.expected import decode_flow
    out = output_dir(out)
    off = output_centre_offset(stage, cfg)
    written = []
    for n, words in sorted(got.items()):
        if n < startup_frames(stage, cfg):
            continue
        stem = Path(names[n - off]).stem
        if stage == "der":
            d = unpack(words, derivative_layout(cfg))
            bits = derivative_bits(cfg)
            arr = np.stack([d["gx"], d["gy"], d["gt"]], -1).astype(
                np.int8 if bits <= 8 else np.int16)
            with atomic_write(out / f"{stem}.der.npy") as f:
                np.save(f, arr)
            grey = (arr.astype(np.int16) >> max(bits - 8, 0)) + 128
            save_grey_png(out / f"{stem}.der.png",
                          np.hstack([grey[..., k].astype(np.uint8) for k in range(3)]))
            written.append(out / f"{stem}.der.npy")
        else:
            flow, valid = decode_flow(words, cfg)
            write_flo(out / f"{stem}.flo", flow)
            save_rgb_png(out / f"{stem}.png", flow_to_rgb(flow))
            written.append(out / f"{stem}.flo")
    return written
