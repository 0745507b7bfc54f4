"""Where the command line finds its frames: bundled data sets and user paths.

The name ``yosemite`` (and ``translating_tree``, ``rubic``) stands for the
copy bundled in ``golden/data``; anything else is a directory of frames or a
video file.  Nothing here reads outside the repository.
"""

from __future__ import annotations

import re
from pathlib import Path

from ridgeflow.golden.io.bundled import BUNDLED, DATA_DIR
from ridgeflow.golden.io.images import load_sequence
from ridgeflow.sim.errors import InputError

__all__ = ["DATA_DIR", "BUNDLED", "resolve_sequence", "load_frames", "parse_slice", "parse_crop",
           "crop_frames"]


def resolve_sequence(arg: str) -> Path:
    """The path of a sequence argument: a bundled name or a user path."""
    if arg in BUNDLED:
        return BUNDLED[arg]["dir"]
    return Path(arg)


def load_frames(arg: str, start=None, stop=None):
    """(frames, names) of a sequence argument; bad input becomes InputError."""
    try:
        return load_sequence(resolve_sequence(arg), start, stop)
    except (ValueError, OSError) as exc:
        raise InputError(str(exc)) from None


def parse_slice(text):
    if text is None:
        return None, None
    m = re.fullmatch(r"\s*(-?\d*)\s*:\s*(-?\d*)\s*", text)
    if not m:
        raise InputError(f"--frames must be A:B (a Python slice), not {text!r}")
    a, b = (int(g) if g else None for g in m.groups())
    return a, b


def parse_crop(text):
    if text is None:
        return None
    m = re.fullmatch(r"(\d+)x(\d+)(?:\+(\d+)\+(\d+))?", text.strip())
    if not m:
        raise InputError(f"--crop must be WxH or WxH+X+Y, not {text!r}")
    w, h = int(m[1]), int(m[2])
    off = (int(m[3]), int(m[4])) if m[3] is not None else None
    if w < 1 or h < 1:
        raise InputError(f"--crop size must be positive, not {text!r}")
    return w, h, off


def crop_frames(frames, crop):
    """Crop every frame to ``crop`` = (w, h, offset or None) or its text form."""
    if crop is None:
        return frames
    if isinstance(crop, str):
        crop = parse_crop(crop)
    w, h, off = crop
    H, W = frames[0].shape
    if w > W or h > H:
        raise InputError(f"crop {w}x{h} is larger than the {W}x{H} frames")
    x, y = off if off is not None else ((W - w) // 2, (H - h) // 2)
    if x + w > W or y + h > H:
        raise InputError(f"crop {w}x{h}+{x}+{y} reaches outside the {W}x{H} frames")
    return [f[y:y + h, x:x + w] for f in frames]
