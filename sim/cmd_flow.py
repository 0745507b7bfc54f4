"""``ridgeflow flow``: flow fields of a sequence as .flo files and colour PNGs."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from golden.flo import write_flo
from golden.flowcolor import flow_to_rgb
from golden.images import save_rgb_png

from .flow_source import add_model_arguments, config_or_error, flow_fields
from .sequences import load_frames

__all__ = ["add_parser", "run_flow", "write_flows"]


def add_parser(sub):
    p = sub.add_parser("flow", help="compute flow fields, write .flo and PNG files",
                       description=__doc__)
    p.add_argument("sequence", help="frame directory, video file, or a bundled name "
                                    "(yosemite, translating_tree, rubic)")
    p.add_argument("--out", required=True, help="output directory")
    add_model_arguments(p)
    p.add_argument("--max-flow", type=float, default=None,
                   help="flow magnitude at full colour saturation (default: per frame)")
    p.add_argument("--invalid-black", action="store_true",
                   help="paint pixels without a valid flow black")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_flow)


def write_flows(sequence, out, model="fixed", config="paper", backend="pysim",
                max_flow=None, invalid_black=False, quiet=False, **options) -> list[Path]:
    cfg = config_or_error(config)
    frames, names = load_frames(sequence)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    n_out = max(0, len(frames) - cfg.frames_needed + 1)
    written = []
    bar = tqdm(total=n_out, unit="frame", desc="flow", disable=quiet or n_out < 2,
               file=sys.stderr)
    for centre, flow, valid in flow_fields(frames, cfg, model, backend, **options):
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


def run_flow(args):
    written = write_flows(args.sequence, args.out, args.model, args.config, args.backend,
                          args.max_flow, args.invalid_black, args.quiet)
    print(f"wrote {len(written) // 2} flow fields (.flo and .png) to {args.out}")
