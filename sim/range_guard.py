"""The range guard of the commands: a warning when the flow core clamped too much flow.

The flow core measures flow in a fixed range: its raw flow is limited to
[``flow_min``, ``flow_max``] (-8 .. 7 px/frame for every bundled
configuration), and the pixels whose raw u or v the limit cut are flagged
``clamped`` (:func:`ridgeflow.golden.flow.ridge.clamp_hit`; bit 33 of the
flow word; the sensor's ``flow_clamped`` register counts them per frame).  A
few such pixels are ill-conditioned texture; many mean that the scene moves
faster than the sensor measures, and the flow (and every obstacle decision made
from it) is wrong there.

:class:`RangeGuard` collects the clamped share of each flow field (clamped
pixels / all pixels of the field, border included: the register's count over
``width * height``) and, when the largest share exceeds
:data:`CLAMPED_SHARE_LIMIT`, prints one line on stderr::

    ridgeflow: warning: the flow core clamped 31.2 % of the pixels (more than 4 % in
    3 of 3 flow fields): the motion exceeds its range of -8..7 px/frame and the
    flow there is wrong; scale the frames down (...) or record at a higher frame rate

naming what brings the motion back in range: smaller frames (``--resize``
where the command has it) or a higher frame rate (docs/envelope.md gives the
envelope).  The commands' JSON gain ``clamped_share``: the largest share of
any flow field (``None`` when there was none, e.g. ``--flow gt``).
"""

from __future__ import annotations

import sys

import numpy as np

__all__ = ["CLAMPED_SHARE_LIMIT", "RangeGuard", "RESIZE_ADVICE", "SCALE_ADVICE"]

#: Largest share of clamped pixels in a flow field that passes without a warning.
#: Ill-conditioned pixels (flat texture, the sky) clamp too: the bundled sequences, all
#: within the range, reach 2.1 % (``paper``, Yosemite) and 3.2 % (``algorithm1``); a ground
#: camera whose floor moves 14-21 px/frame at the bottom rows gives 9-13 % with ``paper``
#: (largest field), a smooth texture translating beyond the range 6-32 %; ``improved``
#: clamps much less (docs/envelope.md).
CLAMPED_SHARE_LIMIT = 0.04

#: What to do, for a command with ``--resize`` (``ridgeflow obstacles``).
RESIZE_ADVICE = ("give --resize WxH with a smaller size (halving the width and height "
                 "halves the motion in px/frame) or record at a higher frame rate")
#: What to do, for the commands without it.
SCALE_ADVICE = ("scale the frames down (halving the width and height halves the motion "
                "in px/frame; ridgeflow obstacles --resize WxH does it) or record at a "
                "higher frame rate")


class RangeGuard:
    """The clamped shares of the flow fields of one run, and the warning.

    Parameters
    ----------
    config : ridgeflow.golden.flow.config.FlowConfig, optional
        The flow core's configuration: the warning names its clamp range
        (default: -8 .. 7 px/frame, every bundled configuration's).
    limit : float
        The share above which :meth:`warn` prints (default
        :data:`CLAMPED_SHARE_LIMIT`).
    """

    def __init__(self, config=None, limit: float = CLAMPED_SHARE_LIMIT):
        self.range = (-8, 7) if config is None else (config.flow_min, config.flow_max)
        self.limit = limit
        self.shares: list[float] = []

    def observe(self, clamped) -> float:
        """Add one flow field's ``clamped`` flags ((H, W) bool); returns its share."""
        clamped = np.asarray(clamped, bool)
        share = float(np.count_nonzero(clamped)) / clamped.size if clamped.size else 0.0
        self.shares.append(share)
        return share

    def observe_words(self, words, cfg) -> float:
        """Add one flow field given as the flow core's words (bit 33: clamped)."""
        from ridgeflow.sim.harness.expected import decode_clamped
        return self.observe(decode_clamped(words, cfg))

    @property
    def max_share(self) -> float | None:
        """The largest share of any field, or None without fields."""
        return max(self.shares) if self.shares else None

    @property
    def fields_over(self) -> int:
        """Fields whose share exceeds the limit."""
        return sum(s > self.limit for s in self.shares)

    def report(self) -> dict:
        """The JSON keys: ``clamped_share`` (the largest share, 4 decimals, or None)."""
        m = self.max_share
        return {"clamped_share": None if m is None else round(m, 4)}

    def message(self, advice: str = SCALE_ADVICE) -> str | None:
        """The warning line (without the ``ridgeflow: warning:`` prefix), or None when
        no field exceeds the limit."""
        if not self.fields_over:
            return None
        return (f"the flow core clamped {100 * self.max_share:.1f} % of the pixels "
                f"(more than {100 * self.limit:g} % in {self.fields_over} of "
                f"{len(self.shares)} flow field{'s' if len(self.shares) != 1 else ''}): the "
                f"motion exceeds its range of {self.range[0]}..{self.range[1]} px/frame "
                f"and the flow there is wrong; {advice}")

    def warn(self, advice: str = SCALE_ADVICE, file=None) -> bool:
        """Print the warning on ``file`` (stderr) if a field exceeds the limit; True if
        it did."""
        text = self.message(advice)
        if text is None:
            return False
        print(f"ridgeflow: warning: {text}", file=file or sys.stderr)
        return True
