"""The sequences bundled with the project, and how each is scored.

``yosemite``, ``translating_tree`` and ``rubic`` are copies kept in
``golden/data`` (attribution in ``golden/data/SOURCES.md``); ``yosemite`` also
carries its published scoring protocol (ground truth of yos9, an 8-pixel border
and the sky excluded).  Only ``yosemite`` has ground truth.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["DATA_DIR", "BUNDLED", "bundled_names"]

#: The bundled data, inside the installed package.
DATA_DIR = Path(__file__).resolve().parent.parent / "data"

#: Bundled sequences: ``dir`` always; ``gt``, ``at``, ``border``, ``sky`` when the
#: sequence has ground truth and a scoring protocol.
BUNDLED = {
    "yosemite": {"dir": DATA_DIR / "yosemite", "gt": DATA_DIR / "yosemite" / "yos9_gt.flo",
                 "at": "yos9.tif", "border": 8, "sky": True},
    "translating_tree": {"dir": DATA_DIR / "translating_tree"},
    "rubic": {"dir": DATA_DIR / "rubic"},
}


def bundled_names() -> list[str]:
    """The names that stand for a bundled sequence, in a stable order."""
    return list(BUNDLED)
