"""Separable 1-D filtering with edge replication, shared by the golden models.

The border rule of every spatial stage is edge replication at the stage's
input: a K-tap mask centred on (y, x) reads x+i clamped to [0, W-1] (x pass)
or y+i clamped to [0, H-1] (y pass).  This is what a streaming window
generator does (hdl/stream/window.py) and what the hardware must match.
"""

from __future__ import annotations

import numpy as np

__all__ = ["fir_axis"]


def fir_axis(x: np.ndarray, taps, axis: int) -> np.ndarray:
    """Correlate ``x`` with ``taps`` along ``axis`` (0 = y, 1 = x), edges replicated.

    ``out[y, x] = sum_i taps[i] * x[y, clamp(x + i - r)]`` for the x axis, with
    ``r = (len(taps) - 1) // 2``.  Integer input gives exact int64 sums; float
    input gives float64.  Zero taps cost nothing.
    """
    taps = tuple(taps)
    r = (len(taps) - 1) // 2
    n = x.shape[axis]
    work = x.astype(np.int64 if np.issubdtype(x.dtype, np.integer) else np.float64,
                    copy=False)
    out = None
    for i, t in enumerate(taps):
        if t == 0:
            continue
        idx = np.clip(np.arange(n) + (i - r), 0, n - 1)
        term = np.take(work, idx, axis=axis)
        term = term * t if t != 1 else term.copy()
        out = term if out is None else out + term
    if out is None:
        out = np.zeros_like(work)
    return out
