"""The two arithmetics the golden models run in.

:class:`IntegerArithmetic` is the bit-exact contract: round half up by shifts,
saturation to signed widths.  Saturators that :attr:`FlowConfig.can_clip`
proves unable to clip are *checked* instead of applied: if one ever fired, the
interval proof (and the hardware that dropped it) would be wrong, and the
model raises.  :class:`RealArithmetic` is the float reference: exact division
by powers of two, and the same range limits (when ``saturate``) so that it
describes the same algorithm without rounding.  With ``byte_derivatives`` it
also keeps the one quantisation that is part of the algorithm's data format
rather than of its arithmetic: the derivative set is stored as three signed
bytes (rounded half up like the integer model).
"""

from __future__ import annotations

import numpy as np

from ridgeflow.golden.fixedpoint import SaturationReport, round_shift, signed_range

__all__ = ["IntegerArithmetic", "RealArithmetic"]


class IntegerArithmetic:
    """Round-half-up shifts and two's-complement saturation on int64 arrays."""

    exact = True

    def __init__(self, config, report: SaturationReport | None = None):
        self.config = config
        self.report = report if report is not None else SaturationReport()

    def shift(self, x, s):
        return round_shift(x, s)

    def clamp(self, x, lo, hi, name):
        """Saturate to [lo, hi]; a proven-unclippable ``name`` is asserted instead."""
        clipped = int(np.count_nonzero((x < lo) | (x > hi)))
        self.report.add(name, clipped, x.size)
        if not self.config.can_clip.get(name, True):
            if clipped:
                raise AssertionError(f"saturator {name!r} proven unable to clip, "
                                     f"but {clipped} values are outside [{lo}, {hi}]")
            return x
        return np.clip(x, lo, hi)

    def saturate(self, x, bits, name):
        lo, hi = signed_range(bits)
        return self.clamp(x, lo, hi, name)


class RealArithmetic:
    """Float64 arithmetic with exact scaling; range limits kept when ``saturate``;
    derivative sets rounded to integers when ``byte_derivatives``."""

    exact = False

    def __init__(self, config, saturate: bool = True, byte_derivatives: bool = True):
        self.config = config
        self.saturate_enabled = saturate
        self.byte_derivatives = byte_derivatives
        self.report = SaturationReport()

    def shift(self, x, s):
        return x / float(1 << s)

    def clamp(self, x, lo, hi, name):
        self.report.add(name, int(np.count_nonzero((x < lo) | (x > hi))), x.size)
        if name == "derivative" and self.byte_derivatives:
            x = np.floor(x + 0.5)
        if not self.saturate_enabled:
            return x
        return np.clip(x, lo, hi)

    def saturate(self, x, bits, name):
        lo, hi = signed_range(bits)
        return self.clamp(x, lo, hi, name)
