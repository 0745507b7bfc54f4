"""The flow algorithm's stages up to the tensor, and velocity smoothing.

Each function takes an arithmetic (:mod:`ridgeflow.golden.flow.arith`) so that the bit-exact
integer model and the float reference share one description of the masks and
the order of operations.  Arrays are (H, W, C) with channels last.

Channel orders
--------------
derivative set: (gx, gy, gt); tensor: (t1, t2, t3, t4, t5, t6) =
(gx*gx, gy*gy, gt*gt, gx*gy, gx*gt, gy*gt).
"""

from __future__ import annotations

import numpy as np

from ridgeflow.golden.flow.filters import fir_axis

__all__ = ["derivative_set", "temporal_smooth", "spatial_smooth",
           "tensor_products", "tensor_smooth", "velocity_smooth", "TENSOR_PAIRS"]

#: (a, b) channel pairs of the smoothed derivatives whose product gives t1..t6.
TENSOR_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def derivative_set(frames, cfg, ar) -> np.ndarray:
    """D(c) = (gx, gy, gt) of the centre frame of ``frames`` (oldest first).

    ``len(frames) == cfg.derivative_window``.  The smoothed centre frame
    ``S = sum(frame_smoothing_taps * frames)`` (the frames around the centre;
    with ``(1,)`` the centre frame itself) is exact; gx, gy: the derivative
    mask across ``S``'s columns and rows; gt: ``cfg.gt_taps`` across the
    frames (the derivative mask over time of ``S``).  Each sum is shifted by
    ``derivative_shift`` (round half up) and saturated to
    +-``derivative_limit``.  Latency in hardware: ``r`` rows + ``r`` pixels
    (``r`` the derivative mask's radius).
    """
    n = cfg.derivative_window
    if len(frames) != n:
        raise ValueError(f"derivative set needs {n} frames, got {len(frames)}")
    taps, smooth = cfg.derivative_taps, cfg.frame_smoothing_taps
    if len(smooth) == 1 and smooth[0] == 1:
        centre = np.asarray(frames[n // 2])
    else:
        r = len(taps) // 2
        centre = None
        for s, f in zip(smooth, frames[r:r + len(smooth)]):
            term = np.asarray(f).astype(np.int64) * s
            centre = term if centre is None else centre + term
    gx = fir_axis(centre, taps, axis=1)
    gy = fir_axis(centre, taps, axis=0)
    gt = None
    for t, f in zip(cfg.gt_taps, frames):
        if t:
            term = np.asarray(f).astype(gx.dtype) * t
            gt = term if gt is None else gt + term
    d = np.stack([gx, gy, gt], axis=-1)
    d = ar.shift(d, cfg.derivative_shift)
    lim = cfg.derivative_limit
    return ar.clamp(d, -lim, lim, "derivative")


def temporal_smooth(dsets, cfg, ar) -> np.ndarray:
    """``sum(temporal_taps[i] * D_i)`` over the derivative sets (oldest first),
    saturated to ``temporal_bits``.  Zero taps read no set."""
    a, b = cfg.temporal_support
    taps = cfg.temporal_taps[a:b + 1]
    if len(dsets) != len(taps):
        raise ValueError(f"temporal smoothing needs {len(taps)} derivative sets, "
                         f"got {len(dsets)}")
    acc = None
    for t, d in zip(taps, dsets):
        term = np.asarray(d).astype(np.int64 if ar.exact else np.float64) * t
        acc = term if acc is None else acc + term
    return ar.saturate(acc, cfg.temporal_bits, "temporal")


def spatial_smooth(g, cfg, ar) -> tuple[np.ndarray, np.ndarray]:
    """Separable ``spatial_taps``: x pass (shift, saturate), then y pass.
    Returns (after x pass, after y pass)."""
    sx = ar.saturate(ar.shift(fir_axis(g, cfg.spatial_taps, 1), cfg.spatial_shift_x),
                     cfg.spatial_bits_x, "spatial_x")
    sy = ar.saturate(ar.shift(fir_axis(sx, cfg.spatial_taps, 0), cfg.spatial_shift_y),
                     cfg.spatial_bits_y, "spatial_y")
    return sx, sy


def tensor_products(s, cfg, ar) -> np.ndarray:
    """The six products (t1..t6), shifted by ``product_shift``, saturated."""
    p = np.stack([s[..., a] * s[..., b] for a, b in TENSOR_PAIRS], axis=-1)
    return ar.saturate(ar.shift(p, cfg.product_shift), cfg.product_bits, "product")


def tensor_smooth(p, cfg, ar) -> tuple[np.ndarray, np.ndarray]:
    """Separable ``tensor_taps`` on the six products: x pass, then y pass."""
    tx = ar.saturate(ar.shift(fir_axis(p, cfg.tensor_taps, 1), cfg.tensor_shift_x),
                     cfg.tensor_bits_x, "tensor_x")
    ty = ar.saturate(ar.shift(fir_axis(tx, cfg.tensor_taps, 0), cfg.tensor_shift_y),
                     cfg.tensor_bits_y, "tensor_y")
    return tx, ty


def velocity_smooth(raw, cfg, ar) -> np.ndarray:
    """Separable ``velocity_taps`` on the raw flow (H, W, 2).

    Integer model: both passes are exact sums (no rounding between them); the
    result is rounded once by ``output_shift`` to ``output_frac_bits``
    fractional bits.  Float model: the normalised average.
    """
    vx = fir_axis(raw, cfg.velocity_taps, 1)
    vy = fir_axis(vx, cfg.velocity_taps, 0)
    if ar.exact:
        return ar.shift(vy, cfg.output_shift)
    return vy / float(1 << (2 * cfg.velocity_shift))
