"""``ridgeflow bench-opencv``: OpenCV's Farneback and DIS beside ours on Yosemite.

The command parses and prints; the work is :mod:`ridgeflow.sim.opencv_bench`.
"""

from __future__ import annotations

import json

from ridgeflow.sim.opencv_bench import bench_opencv
from ridgeflow.sim.cli.options import add_command
from ridgeflow.sim import opencv_bench

__all__ = ["add_parser"]


def add_parser(sub):
    p = add_command(sub, "bench-opencv", __doc__, "OpenCV Farneback and DIS beside ours on Yosemite", opencv_bench.__doc__)
    p.add_argument("--repeat", type=int, default=5,
                   help="timed OpenCV calls per method (median; default 5)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_bench_opencv)


def run_bench_opencv(args):
    from ridgeflow.sim.errors import InputError
    if args.repeat < 1:
        raise InputError(f"--repeat must be >= 1, not {args.repeat}")
    r = bench_opencv(args.repeat)
    if args.json:
        print(json.dumps(r))
        return
    w, h = r["frame_size"]
    print(f"Yosemite {w}x{h}, sky and 8-pixel border excluded, on {r['machine']} "
          f"(OpenCV {r['opencv']}, {r['opencv_threads']} threads)")
    print(f"  {'method':28s} {'frames':14s} {'AAE deg':>8s} {'std':>7s} {'EPE px':>7s} "
          f"{'ms/frame':>9s}")
    for row in r["results"]:
        print(f"  {row['method']:28s} {row['frames']:14s} {row['aae_deg']:8.3f} "
              f"{row['aae_std_deg']:7.3f} {row['epe_px']:7.3f} "
              f"{1000 * row['seconds_per_frame']:9.1f}")
    print("  ours in hardware (flow core, 100 MHz, one pixel per clock): "
          + ", ".join(f"{x['width']}x{x['height']} {x['fps']:.1f} frames/s" for x in r["hardware"]))
    print(f"  ({r['hardware_formula']})")
