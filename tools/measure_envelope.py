"""Measure the flow core's envelope: accuracy and clamping against the speed of motion.

Usage::

    .venv/bin/python tools/measure_envelope.py [--json] [--size WxH] [--speeds LIST]

A random texture (white noise low-passed by a Gaussian of ``sigma`` px, scaled to
grey levels 10..240) translates by ``speed`` px/frame, exactly (a phase ramp in the
Fourier domain: no interpolation blur), in a direction (``+x``: u = speed; ``+y``:
v = speed, the direction of a ground camera's floor flow).  Each configuration's
integer model (:class:`ridgeflow.golden.flow.model.FlowModel`, ``fixed``: the
hardware's contract, bit for bit) computes one flow field from
``frames_needed`` frames, and the script reports per configuration, texture,
direction and speed:

- ``epe``: mean end-point error (px/frame) over the valid pixels (the interior,
  ``config.border`` px from the edges, where the tensor is not singular);
- ``median``: the median estimated speed along the direction of motion;
- ``clamped``: the share of the field's pixels whose raw flow was clamped
  (:attr:`~ridgeflow.golden.flow.model.FlowStages.clamped_share`, what the
  sensor's ``flow_clamped`` register counts over width x height).

Below each table: ``accurate up to``, the largest speed up to which every
measured speed has ``epe`` at most :data:`ACCURATE` of the speed, and ``warns
from``, the smallest speed whose clamped share exceeds the command line's
warning limit (:data:`ridgeflow.sim.range_guard.CLAMPED_SHARE_LIMIT`).

The integer model is deterministic: the figures do not depend on the machine,
only on the configuration, the texture's seed and these parameters.  docs/envelope.md
shows the default run.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.sim.range_guard import CLAMPED_SHARE_LIMIT

SPEEDS = (0.5, 1, 1.5, 2, 2.5, 3, 3.5, 4, 4.5, 5, 5.5, 6, 6.5, 7, 7.5, 8, 9, 10, 11, 12)
#: "Accurate": a mean end-point error of at most this share of the speed.
ACCURATE = 0.10
TEXTURES = {"fine": 1.5, "smooth": 4.0}          # name: Gaussian sigma, px
DIRECTIONS = {"+x": (1.0, 0.0), "+y": (0.0, 1.0)}


def translating_texture(n, h, w, du, dv, sigma, seed=0):
    """``n`` frames (uint8, oldest first) of a texture moving (du, dv) px/frame, exactly."""
    pad = 64
    H, W = h + 2 * pad, w + 2 * pad
    rng = np.random.default_rng(seed)
    fy = np.fft.fftfreq(H)[:, None]
    fx = np.fft.fftfreq(W)[None, :]
    spectrum = np.fft.fft2(rng.standard_normal((H, W)))
    spectrum *= np.exp(-2 * (np.pi * sigma) ** 2 * (fx ** 2 + fy ** 2))
    frames = []
    for k in range(n):
        shift = np.exp(-2j * np.pi * (fx * du * k + fy * dv * k))
        frames.append(np.real(np.fft.ifft2(spectrum * shift))[pad:pad + h, pad:pad + w])
    lo, hi = min(f.min() for f in frames), max(f.max() for f in frames)
    return [np.clip((f - lo) / (hi - lo) * 230 + 10 + 0.5, 0, 255).astype(np.uint8)
            for f in frames]


def measure(config, speed, direction, texture, size=(128, 96), seed=0):
    cfg = CONFIGS[config]
    w, h = size
    ex, ey = DIRECTIONS[direction]
    frames = translating_texture(cfg.frames_needed, h, w, speed * ex, speed * ey,
                                 TEXTURES[texture], seed)
    st = FlowModel(cfg).flow(frames)
    flow = st.flow_px[st.valid]
    err = np.hypot(flow[:, 0] - speed * ex, flow[:, 1] - speed * ey)
    along = flow[:, 0] * ex + flow[:, 1] * ey
    return {"config": config, "texture": texture, "direction": direction, "speed": speed,
            "epe": round(float(err.mean()), 3) if err.size else None,
            "median": round(float(np.median(along)), 3) if along.size else None,
            "clamped": round(st.clamped_share, 4),
            "valid": round(float(st.valid.mean()), 4)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--json", action="store_true", help="one JSON list instead of tables")
    p.add_argument("--size", default="128x96", help="frame size WxH (default 128x96)")
    p.add_argument("--speeds", default=None, help="comma-separated speeds, px/frame")
    p.add_argument("--configs", default="paper,improved", help="configurations")
    args = p.parse_args(argv)
    w, _, h = args.size.partition("x")
    size = (int(w), int(h))
    speeds = SPEEDS if args.speeds is None else tuple(float(s) for s in args.speeds.split(","))
    rows = [measure(c, s, d, t, size) for c in args.configs.split(",")
            for t in TEXTURES for d in DIRECTIONS for s in speeds]
    if args.json:
        json.dump(rows, sys.stdout)
        print()
        return 0
    for c in args.configs.split(","):
        cfg = CONFIGS[c]
        print(f"\n{c}: raw flow clamped to [{cfg.flow_min}, {cfg.flow_max}] px/frame; "
              f"mean EPE px/frame / median speed / clamped %")
        cols = [(t, d) for t in TEXTURES for d in DIRECTIONS]
        print("| speed | " + " | ".join(f"{t} (sigma {TEXTURES[t]}), {d}" for t, d in cols)
              + " |")
        print("|---:|" + "---|" * len(cols))
        def row(t, d, s):
            return next(r for r in rows if (r["config"], r["texture"], r["direction"],
                                            r["speed"]) == (c, t, d, s))
        for s in speeds:
            cells = [f"{row(t, d, s)['epe']:.2f} / {row(t, d, s)['median']:.2f} / "
                     f"{100 * row(t, d, s)['clamped']:.1f}" for t, d in cols]
            print(f"| {s:g} | " + " | ".join(cells) + " |")
        accurate, warns = [], []
        for t, d in cols:
            ok = 0.0
            for s in speeds:
                if row(t, d, s)["epe"] > ACCURATE * s:
                    break
                ok = s
            accurate.append(f"{ok:g}")
            over = [s for s in speeds if row(t, d, s)["clamped"] > CLAMPED_SHARE_LIMIT]
            warns.append(f"{over[0]:g}" if over else "never")
        print(f"| accurate up to | " + " | ".join(accurate) + " |")
        print(f"| warns from | " + " | ".join(warns) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
