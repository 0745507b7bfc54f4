"""Where the command line finds its frames: bundled data sets and user paths.

The name ``yosemite`` (and ``translating_tree``, ``rubic``) stands for the
copy bundled in ``golden/data``; anything else is a directory of frames or a
video file.  Nothing here reads outside the repository.
"""

from __future__ import annotations

from pathlib import Path

from golden.images import load_sequence

from .cli import CLIError

__all__ = ["DATA_DIR", "BUNDLED", "resolve_sequence", "load_frames"]

DATA_DIR = Path(__file__).resolve().parent.parent / "golden" / "data"

#: Bundled sequences; ``yosemite`` also carries its scoring protocol.
BUNDLED = {
    "yosemite": {"dir": DATA_DIR / "yosemite", "gt": DATA_DIR / "yosemite" / "yos9_gt.flo",
                 "at": "yos9.tif", "border": 8, "sky": True},
    "translating_tree": {"dir": DATA_DIR / "translating_tree"},
    "rubic": {"dir": DATA_DIR / "rubic"},
}


def resolve_sequence(arg: str) -> Path:
    """The path of a sequence argument: a bundled name or a user path."""
    if arg in BUNDLED:
        return BUNDLED[arg]["dir"]
    return Path(arg)


def load_frames(arg: str, start=None, stop=None):
    """(frames, names) of a sequence argument; bad input becomes CLIError."""
    try:
        return load_sequence(resolve_sequence(arg), start, stop)
    except (ValueError, OSError) as exc:
        raise CLIError(str(exc)) from None
