"""The main job on bundled data, everything under one folder (``ridgeflow demo``).

Scores every configuration (or those given) and golden model on the bundled
Yosemite with the published protocol, and writes the flow of yos9 (colour PNG and
.flo) next to the colour-coded ground truth, plus ``scores.json``.  With
``hardware`` it also simulates each configuration's flow core in Verilator on
yos9's window (checked bit for bit against the integer model) and writes
``yos9_<config>_hardware.png`` and ``yos9_<config>_hardware_vs_truth.png`` (the
hardware's flow, left, beside the ground truth, right).
"""

from __future__ import annotations

import json

import numpy as np

from ridgeflow.golden.flow.config import config_names
from ridgeflow.golden.flow.metrics import yosemite_mask
from ridgeflow.golden.io.atomic import write_atomic
from ridgeflow.golden.io.flo import read_flo, write_flo
from ridgeflow.golden.io.flowcolor import colour_wheel_legend, flow_to_rgb
from ridgeflow.golden.io.images import save_rgb_png
from ridgeflow.sim.errors import output_dir
from ridgeflow.sim.evaluation import evaluate
from ridgeflow.sim.flow_source import config_or_error, flow_fields, hdl_builds
from ridgeflow.sim.sequences import BUNDLED, load_frames

__all__ = ["demo"]


def demo(out, configs=None, hardware=False, log=print) -> list[dict]:
    """Run the demo into folder ``out``; returns the scores (also in ``scores.json``).

    ``log(text)`` gets one line per score and picture.
    """
    out = output_dir(out)
    yos = BUNDLED["yosemite"]
    gt = read_flo(yos["gt"])
    scale = float(np.abs(gt[yosemite_mask(gt)]).max()) * 1.05
    save_rgb_png(out / "yos9_ground_truth.png", flow_to_rgb(gt, scale))
    save_rgb_png(out / "colour_wheel.png", colour_wheel_legend(96))
    frames, names = load_frames("yosemite")
    scores = []
    for name in configs or config_names():
        cfg = config_or_error(name)
        for model in ("fixed", "float"):
            r = evaluate("yosemite", model=model, config=name)
            scores.append(r)
            log(f"{name:12s} {model:5s} AAE {r['aae_deg']:6.3f} deg  "
                  f"EPE {r['epe_px']:.3f} px  density {100 * r['density']:.1f} %")
        i = names.index(yos["at"])
        half = cfg.frames_needed // 2
        (_, flow, valid), = flow_fields(frames[i - half:i + half + 1], cfg, "fixed")
        write_flo(out / f"yos9_{name}_fixed.flo", flow)
        save_rgb_png(out / f"yos9_{name}_fixed.png", flow_to_rgb(flow, scale))
        if hardware and not hdl_builds(cfg):
            log(f"{name:12s} hardware: none (hdl/ does not build this configuration)")
        elif hardware:
            (_, hw, _), = flow_fields(frames[i - half:i + half + 1], cfg, "hdl", "verilator")
            rgb = flow_to_rgb(hw, scale)
            save_rgb_png(out / f"yos9_{name}_hardware.png", rgb)
            gap = np.full((rgb.shape[0], 8, 3), 255, np.uint8)
            save_rgb_png(out / f"yos9_{name}_hardware_vs_truth.png",
                         np.concatenate([rgb, gap, flow_to_rgb(gt, scale)], axis=1))
            log(f"{name:12s} hardware (Verilator): bit-exact with the integer model, "
                  f"pictured in yos9_{name}_hardware_vs_truth.png")
    write_atomic(out / "scores.json", json.dumps(scores, indent=2))
    log(f"pictures, flow fields and scores.json written to {out}/")
    return scores
