"""``ridgeflow obstacles``: obstacle masks from the flow, written and/or scored.

The command parses and prints; the work is :mod:`ridgeflow.sim.obstacles`.
"""

from __future__ import annotations

import json

from ridgeflow.sim.cli.options import add_model_arguments
from ridgeflow.sim.obstacles import obstacles
from ridgeflow.sim.cli.options import add_command
from ridgeflow.sim import obstacles as obstacles_module

__all__ = ["add_parser"]


def add_parser(sub):
    p = add_command(sub, "obstacles", __doc__, "detect obstacles from the flow; write or score masks", obstacles_module.__doc__)
    p.add_argument("dir", metavar="DIR",
                   help="scene directory, a directory of scene directories, a frame "
                        "directory or a video (these two with --camera)")
    p.add_argument("--camera", default=None, metavar="FILE",
                   help="camera file: JSON with focal_px, cx, cy, height_m, pitch_deg "
                        "(default: each scene's camera.json)")
    p.add_argument("--resize", default=None, metavar="WxH",
                   help="scale the frames (and the camera) to WxH first")
    p.add_argument("--max-frames", type=int, default=None, metavar="N",
                   help="only the first N frames of each sequence")
    p.add_argument("--out", default=None, help="output directory for masks and overlays")
    p.add_argument("--json", action="store_true",
                   help="score against the ground-truth masks and print one JSON object")
    p.add_argument("--gt-masks", default=None, metavar="MASKDIR",
                   help="ground-truth masks (default: each scene's masks/; for several "
                        "scenes MASKDIR/<scene>/)")
    p.add_argument("--flow", choices=("estimated", "gt"), default="estimated",
                   help="flow source: the flow model (default) or the scene's exact flow")
    add_model_arguments(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_obstacles)


def run_obstacles(args):
    r = obstacles(args.dir, args.camera, args.out, args.json, args.gt_masks, args.model,
                  args.config, args.backend, args.flow, args.quiet, args.resize,
                  args.max_frames)
    if args.json:
        print(json.dumps(r))
    else:
        print(f"wrote {r['frames']} obstacle masks and overlays, an animated overlay and the "
              f"ego-motion for {len(r['scenes'])} sequence(s) to {args.out}")
