"""The obstacle detector's pre-filter: a second separable smoothing of the flow core's ``v``.

Step 0 of :mod:`ridgeflow.golden.obstacle.model` (``ObstacleParams.prefilter_taps``,
the flow core's velocity mask ``[1 1 1 2 1 1 1]`` by default; ``ridgeflow
obstacle-bench --param prefilter_taps=TAPS`` to try others).  The arithmetic is the flow core's
velocity smoothing (:func:`ridgeflow.golden.flow.stages.velocity_smooth`) on one
channel, so the obstacle pipeline's two :class:`~ridgeflow.hdl.stream.fir.FIR1D`
passes compute it bit for bit.  The sums are exact, the edges replicated along each
axis and the rounding done once at the end, so the order of the passes does not
matter: the model sums along ``x`` then ``y``, the hardware along ``y`` first (its
line buffer then holds the 13-bit input, not 16-bit ``x`` sums), then ``x`` with the
rounding; the valid flag goes with the centre tap.

Format: input and output ``v`` in s4.8 (value/256 px/frame), the output
rounded half up once by ``log2(sum(taps)^2)`` bits; edges replicated (the
same window at the frame's edges as every stage of the flow core); the valid
flag is the centre pixel's.  The integer model saturates ``v`` to s12 before and
after it, as the pipeline does.  Latency in hardware: ``len(taps) // 2`` rows plus
``len(taps) // 2`` pixels plus the adder trees' registers; one pixel per
clock.
"""

from __future__ import annotations

import numpy as np

from ridgeflow.golden.fixedpoint import round_shift
from ridgeflow.golden.flow.filters import fir_axis

__all__ = ["MAX_PREFILTER_TAPS", "parse_prefilter", "prefilter_shift", "prefilter_v",
           "prefilter_float"]

#: The longest mask accepted (the flow core's window blocks take at most 15 taps).
MAX_PREFILTER_TAPS = 15


def prefilter_shift(taps) -> int:
    """The rounding shift of a mask: ``log2(sum(taps)^2)``; ``ValueError`` unless
    ``taps`` is an odd number (1 to 15) of integers >= 0 whose sum is a power of two."""
    taps = tuple(taps)
    if not 1 <= len(taps) <= MAX_PREFILTER_TAPS or len(taps) % 2 != 1:
        raise ValueError(f"a pre-filter mask has an odd number of taps, 1 to "
                         f"{MAX_PREFILTER_TAPS}, not {len(taps)}")
    if not all(isinstance(t, int) and not isinstance(t, bool) and t >= 0 for t in taps):
        raise ValueError(f"pre-filter taps are integers >= 0, not {taps!r}")
    total = sum(taps)
    if total <= 0 or total & (total - 1):
        raise ValueError(f"pre-filter taps must sum to a power of two, not {total}")
    return 2 * (total.bit_length() - 1)


def parse_prefilter(text: str) -> tuple[int, ...]:
    """``"1,1,1,2,1,1,1"`` -> the mask; ``ValueError`` with the reason otherwise."""
    try:
        taps = tuple(int(t) for t in str(text).split(","))
    except ValueError:
        raise ValueError(f"pre-filter taps are integers separated by commas, not "
                         f"{text!r}") from None
    prefilter_shift(taps)
    return taps


def prefilter_v(v, taps) -> np.ndarray:
    """``v`` (s4.8 integers, (H, W)) smoothed by ``taps`` along ``x`` then ``y`` (exact
    sums, one rounding half up).  The valid flag is not changed (the centre pixel's)."""
    shift = prefilter_shift(taps)
    v = np.asarray(v)
    if v.ndim != 2 or not np.issubdtype(v.dtype, np.integer):
        raise ValueError(f"v must be a 2-D integer array (s4.8), not {v.dtype} {v.shape}")
    total = fir_axis(fir_axis(v.astype(np.int64), taps, 1), taps, 0)
    return np.asarray(round_shift(total, shift), dtype=np.int64)


def prefilter_float(v, taps) -> np.ndarray:
    """The float model's pre-filter: ``v`` (px/frame floats) smoothed by the normalised
    mask along ``x`` then ``y``, edges replicated."""
    prefilter_shift(taps)
    total = float(sum(taps)) ** 2
    return fir_axis(fir_axis(np.asarray(v, dtype=np.float64), taps, 1), taps, 0) / total
