"""Flow fields of a sequence written as .flo files and colour PNGs (``ridgeflow flow``, ``sim --out``)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ridgeflow.golden.io.flo import write_flo
from ridgeflow.golden.io.flowcolor import flow_to_rgb
from ridgeflow.golden.io.images import save_rgb_png
from ridgeflow.hdl.flow.stage_tops import output_centre_offset, startup_frames

from ridgeflow.sim.errors import output_dir
from ridgeflow.sim.flow_source import config_or_error, flow_fields
from ridgeflow.sim.sequences import load_frames

__all__ = ["write_flows", "write_stage_outputs"]


def write_flows(sequence, out, model="fixed", config="paper", backend="pysim",
                max_flow=None, invalid_black=False, quiet=False, **options) -> list[Path]:
    cfg = config_or_error(config)
    frames, names = load_frames(sequence)
    fields = flow_fields(frames, cfg, model, backend, **options)
    out = output_dir(out)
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
            np.save(out / f"{stem}.der.npy", arr)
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
