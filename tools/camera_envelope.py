"""A ground camera's floor flow and the speeds the flow core measures, from a camera file.

Usage::

    .venv/bin/python tools/camera_envelope.py CAMERA.json [--fps R] [--resize WxH]
                                              [--limits 2.5,4,7]

For a camera at height ``h`` (m) above a flat floor, focal length ``f`` (px), pitched
down by ``theta``, moving forward at ``V`` m/s and taking ``R`` frames/s, the floor at
image row ``y`` (from the principal point, down) moves vertically by

    v(y) = (V / R) / (f h) * s(y)^2,    s(y) = y cos(theta) + f sin(theta)

px/frame (docs/envelope.md); ``s`` grows with ``y``, so the bottom row ``y_b = height
- 1 - cy`` has the largest ``v``, and the speed at which it reaches a limit ``v_max``
px/frame is

    V_max = v_max * R * f * h / s(y_b)^2.

The script prints ``s(y_b)``, ``v`` of the bottom row per m/s, and ``V_max`` for each
limit of ``--limits`` (px/frame: by default the accurate ranges of docs/envelope.md
for ``paper`` and ``improved`` on fine texture, 2.5 and 3, on smooth texture, 4
and 5, and the clamp, 7).  ``--resize WxH`` scales the camera as ``ridgeflow
obstacles --resize`` does (focal length by the geometric mean of the two scales,
principal point with the pixel grid); ``--fps`` defaults to the file's
``frame_rate_hz``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys


def scaled(cam: dict, size) -> dict:
    """The camera for frames resized to ``size`` (as ``ridgeflow obstacles --resize``)."""
    if size is None:
        return dict(cam)
    nw, nh = size
    sx, sy = nw / cam["width"], nh / cam["height"]
    return dict(cam, focal_px=cam["focal_px"] * math.sqrt(sx * sy),
                cx=(cam["cx"] + 0.5) * sx - 0.5, cy=(cam["cy"] + 0.5) * sy - 0.5,
                width=nw, height=nh)


def bottom_row_s(cam: dict) -> float:
    theta = math.radians(cam["pitch_deg"])
    y = cam["height"] - 1 - cam["cy"]
    return y * math.cos(theta) + cam["focal_px"] * math.sin(theta)


def envelope(cam: dict, fps: float, limits) -> dict:
    s = bottom_row_s(cam)
    f, h = cam["focal_px"], cam["height_m"]
    per_mps = s * s / (fps * f * h)                    # px/frame of the bottom row per m/s
    return {"width": cam["width"], "height": cam["height"], "focal_px": round(f, 2),
            "fps": fps, "s_bottom_px": round(s, 2),
            "bottom_v_px_per_frame_per_mps": round(per_mps, 3),
            "max_speed_mps": {f"{v:g}": round(v / per_mps, 3) for v in limits}}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("camera", help="camera file (JSON: focal_px, cx, cy, height_m, "
                                  "pitch_deg, width, height[, frame_rate_hz])")
    p.add_argument("--fps", type=float, default=None, help="frame rate, frames/s")
    p.add_argument("--resize", default=None, metavar="WxH", help="frames resized to WxH")
    p.add_argument("--limits", default="2.5,3,4,5,7", help="v limits, px/frame")
    args = p.parse_args(argv)
    with open(args.camera) as fh:
        cam = json.load(fh)
    fps = args.fps if args.fps is not None else cam.get("frame_rate_hz")
    if fps is None:
        p.error("give --fps (the camera file has no frame_rate_hz)")
    size = None
    if args.resize:
        w, _, h = args.resize.lower().partition("x")
        size = (int(w), int(h))
    limits = [float(v) for v in args.limits.split(",")]
    print(json.dumps(envelope(scaled(cam, size), fps, limits)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
