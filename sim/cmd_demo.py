"""``ridgeflow demo``: the main job on bundled data, everything under one folder.

Scores every configuration (or those of ``--config``) and golden model on the
bundled Yosemite with the published protocol, and writes the flow of yos9 (colour PNG and .flo) next to
the colour-coded ground truth, plus ``scores.json``.  With ``--hardware`` it
also simulates each configuration's flow core in Verilator on yos9's window
(checked bit for bit against the integer model) and writes
``yos9_<config>_hardware.png`` and ``yos9_<config>_hardware_vs_truth.png``
(the hardware's flow, left, beside the ground truth, right).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from golden.config import config_names
from golden.flo import read_flo, write_flo
from golden.flowcolor import colour_wheel_legend, flow_to_rgb
from golden.images import save_rgb_png
from golden.metrics import yosemite_mask

from .cmd_eval import evaluate
from .flow_source import config_or_error, flow_fields
from .sequences import BUNDLED, load_frames

__all__ = ["add_parser", "run_demo"]


def add_parser(sub):
    p = sub.add_parser("demo", help="score and picture the bundled Yosemite",
                       description=__doc__)
    p.add_argument("--out", default="build/demo", help="output folder (default build/demo)")
    p.add_argument("--hardware", action="store_true",
                   help="also picture the flow of the simulated hardware (Verilator)")
    p.add_argument("--config", action="append", choices=config_names(), metavar="NAME",
                   help="only this configuration (repeatable; default: all of "
                        f"{', '.join(config_names())})")
    p.set_defaults(func=run_demo)


def run_demo(args):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    yos = BUNDLED["yosemite"]
    gt = read_flo(yos["gt"])
    scale = float(np.abs(gt[yosemite_mask(gt)]).max()) * 1.05
    save_rgb_png(out / "yos9_ground_truth.png", flow_to_rgb(gt, scale))
    save_rgb_png(out / "colour_wheel.png", colour_wheel_legend(96))
    frames, names = load_frames("yosemite")
    scores = []
    for name in args.config or config_names():
        cfg = config_or_error(name)
        for model in ("fixed", "float"):
            r = evaluate("yosemite", model=model, config=name)
            scores.append(r)
            print(f"{name:12s} {model:5s} AAE {r['aae_deg']:6.3f} deg  "
                  f"EPE {r['epe_px']:.3f} px  density {100 * r['density']:.1f} %")
        i = names.index(yos["at"])
        half = cfg.frames_needed // 2
        (_, flow, valid), = flow_fields(frames[i - half:i + half + 1], cfg, "fixed")
        write_flo(out / f"yos9_{name}_fixed.flo", flow)
        save_rgb_png(out / f"yos9_{name}_fixed.png", flow_to_rgb(flow, scale))
        if args.hardware:
            (_, hw, _), = flow_fields(frames[i - half:i + half + 1], cfg, "hdl", "verilator")
            rgb = flow_to_rgb(hw, scale)
            save_rgb_png(out / f"yos9_{name}_hardware.png", rgb)
            gap = np.full((rgb.shape[0], 8, 3), 255, np.uint8)
            save_rgb_png(out / f"yos9_{name}_hardware_vs_truth.png",
                         np.concatenate([rgb, gap, flow_to_rgb(gt, scale)], axis=1))
            print(f"{name:12s} hardware (Verilator): bit-exact with the integer model, "
                  f"pictured in yos9_{name}_hardware_vs_truth.png")
    (out / "scores.json").write_text(json.dumps(scores, indent=2))
    print(f"pictures, flow fields and scores.json written to {out}/")
