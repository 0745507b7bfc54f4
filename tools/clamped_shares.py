"""The clamped share of every flow field of sequences, per configuration (docs/envelope.md).

Usage::

    .venv/bin/python tools/clamped_shares.py [SEQUENCE ...] [--configs paper,improved,...]

SEQUENCE: a bundled name (yosemite, translating_tree, rubic: the default) or a
frame directory.  For each sequence and configuration, the integer model's flow
fields along the sequence and the largest and median share of pixels whose raw
flow was clamped (:attr:`ridgeflow.golden.flow.model.FlowStages.clamped_share`:
what the sensor's ``flow_clamped`` register counts, over width x height), the
figure the command line's range guard compares with
:data:`ridgeflow.sim.range_guard.CLAMPED_SHARE_LIMIT`.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.sim.range_guard import CLAMPED_SHARE_LIMIT
from ridgeflow.sim.sequences import load_frames


def shares(frames, config):
    return [st.clamped_share for _, st in FlowModel(CONFIGS[config]).run(frames)]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("sequences", nargs="*", default=["yosemite", "translating_tree", "rubic"])
    p.add_argument("--configs", default="paper,algorithm1,improved")
    args = p.parse_args(argv)
    print(f"| sequence | frames | configuration | fields | largest share | median | "
          f"fields over {100 * CLAMPED_SHARE_LIMIT:g} % |")
    print("|---|---:|---|---:|---:|---:|---:|")
    for seq in args.sequences:
        frames, _ = load_frames(seq)
        h, w = frames[0].shape
        for c in args.configs.split(","):
            s = shares(frames, c)
            print(f"| {seq} | {len(frames)} ({w}x{h}) | `{c}` | {len(s)} | "
                  f"{100 * max(s):.2f} % | {100 * float(np.median(s)):.2f} % | "
                  f"{sum(x > CLAMPED_SHARE_LIMIT for x in s)} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
