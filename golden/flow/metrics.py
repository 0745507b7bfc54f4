"""Flow accuracy measures: Barron's average angular error and end-point error.

The angular error of Barron, Fleet and Beauchemin (IJCV 1994) is the angle,
in degrees, between the space-time direction vectors ``(u, v, 1)`` of the
estimate and ``(u_gt, v_gt, 1)`` of the ground truth.  The published Yosemite
numbers exclude the sky (:func:`yosemite_mask`) and an 8-pixel border and
average over all remaining pixels (100 % density)::

    score(flow, gt, mask=yosemite_mask(gt), border=8)
"""

from __future__ import annotations

import numpy as np

from ridgeflow.golden.io.flo import unknown_mask

__all__ = ["angular_error_deg", "endpoint_error", "score", "yosemite_mask"]


def _check_pair(flow, gt) -> tuple[np.ndarray, np.ndarray]:
    flow = np.asarray(flow, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    for what, a in (("flow", flow), ("ground truth", gt)):
        if a.ndim != 3 or a.shape[2] != 2:
            raise ValueError(f"{what} must have shape (H, W, 2), not {a.shape}")
    if flow.shape != gt.shape:
        raise ValueError(f"flow is {flow.shape[1]}x{flow.shape[0]} but ground truth is "
                         f"{gt.shape[1]}x{gt.shape[0]}")
    return flow, gt


def angular_error_deg(flow: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-pixel angular error in degrees.

    ``degrees(arccos(clip(c, -1, 1)))`` with
    ``c = (u u_gt + v v_gt + 1) / sqrt((u^2 + v^2 + 1) (u_gt^2 + v_gt^2 + 1))``,
    computed in float64.

    Parameters
    ----------
    flow, gt : array_like
        ``(H, W, 2)`` arrays of ``(u, v)``: estimate and ground truth.

    Returns
    -------
    numpy.ndarray
        ``(H, W)`` float64 errors in ``[0, 180)``; NaN where an input is NaN.

    Raises
    ------
    ValueError
        If the shapes differ (``"flow is WxH but ground truth is WxH"``) or
        are not ``(H, W, 2)``.
    """
    flow, gt = _check_pair(flow, gt)
    u, v = flow[..., 0], flow[..., 1]
    ug, vg = gt[..., 0], gt[..., 1]
    with np.errstate(invalid="ignore", over="ignore"):
        # Same operation order in numerator and norms, so that identical
        # vectors give a cosine of exactly 1 (sqrt(s * s) == s in IEEE).
        dot = u * ug + v * vg + 1.0
        n1 = u * u + v * v + 1.0
        n2 = ug * ug + vg * vg + 1.0
        cos = np.clip(dot / np.sqrt(n1 * n2), -1.0, 1.0)
        return np.degrees(np.arccos(cos))


def endpoint_error(flow: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-pixel end-point error ``hypot(u - u_gt, v - v_gt)`` in pixels.

    Parameters
    ----------
    flow, gt : array_like
        ``(H, W, 2)`` arrays of ``(u, v)``: estimate and ground truth.

    Returns
    -------
    numpy.ndarray
        ``(H, W)`` float64 errors.

    Raises
    ------
    ValueError
        If the shapes differ or are not ``(H, W, 2)``.
    """
    flow, gt = _check_pair(flow, gt)
    with np.errstate(invalid="ignore", over="ignore"):
        return np.hypot(flow[..., 0] - gt[..., 0], flow[..., 1] - gt[..., 1])


def _check_plane(name: str, a, shape: tuple[int, int]) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 2:
        raise ValueError(f"{name} must have shape (H, W) = {shape}, not {a.shape}")
    if a.shape != shape:
        raise ValueError(f"{name} is {a.shape[1]}x{a.shape[0]} but the flow is "
                         f"{shape[1]}x{shape[0]}")
    return a.astype(bool, copy=False)


def score(flow: np.ndarray, gt: np.ndarray, valid: np.ndarray | None = None,
          mask: np.ndarray | None = None, border: int = 0) -> dict:
    """Score a flow field against ground truth.

    The scored pixels are those where ``mask`` is True, the ground truth is
    known (not :func:`ridgeflow.golden.io.flo.unknown_mask`) and the pixel is at least
    ``border`` pixels from every edge (row and column indices in
    ``[border, H - border)`` and ``[border, W - border)``).  Every scored
    pixel counts in the averages, whatever its ``valid`` flag.

    Parameters
    ----------
    flow, gt : array_like
        ``(H, W, 2)`` arrays of ``(u, v)``: estimate and ground truth.
    valid : array_like of bool, optional
        ``(H, W)`` flags of the estimator's confident pixels; only used for
        ``density``.
    mask : array_like of bool, optional
        ``(H, W)`` pixels to consider; default all.
    border : int, optional
        Width of the excluded frame around the image; default 0.

    Returns
    -------
    dict
        ``aae_deg`` (mean angular error, degrees), ``aae_std_deg``
        (population standard deviation), ``epe_px`` (mean end-point error),
        ``density`` (fraction of scored pixels with ``valid`` True; 1.0 when
        ``valid`` is None) as floats, and ``pixels`` (number scored) as int.

    Raises
    ------
    ValueError
        If shapes differ, ``border`` is negative or not an integer, or no
        pixel is left to score.
    """
    ae = angular_error_deg(flow, gt)
    epe = endpoint_error(flow, gt)
    shape = ae.shape
    if isinstance(border, (bool, np.bool_)) or not isinstance(border, (int, np.integer)):
        raise ValueError(f"border must be an integer, not {border!r}")
    if border < 0:
        raise ValueError(f"border must be >= 0, not {border}")
    keep = ~unknown_mask(np.asarray(gt))
    if mask is not None:
        keep &= _check_plane("mask", mask, shape)
    inner = np.zeros(shape, dtype=bool)
    inner[border:shape[0] - border, border:shape[1] - border] = True
    keep &= inner
    n = int(np.count_nonzero(keep))
    if n == 0:
        raise ValueError(f"no pixels left to score in the {shape[1]}x{shape[0]} field "
                         f"(border={border}, mask and unknown ground truth excluded)")
    if valid is None:
        density = 1.0
    else:
        density = float(np.count_nonzero(_check_plane("valid", valid, shape)[keep])) / n
    a = ae[keep]
    return {
        "aae_deg": float(np.mean(a)),
        "aae_std_deg": float(np.std(a)),
        "epe_px": float(np.mean(epe[keep])),
        "density": density,
        "pixels": n,
    }


def yosemite_mask(gt: np.ndarray) -> np.ndarray:
    """Pixels of the Yosemite ground truth that are not sky.

    The sky of ``yos9_gt.flo`` is exactly ``(u, v) == (2, 0)`` (20,721
    pixels); it is excluded from the published scores.

    Parameters
    ----------
    gt : array_like
        ``(H, W, 2)`` Yosemite ground-truth flow.

    Returns
    -------
    numpy.ndarray
        ``(H, W)`` bool, False on the sky.

    Raises
    ------
    ValueError
        If ``gt`` is not ``(H, W, 2)``.
    """
    gt = np.asarray(gt)
    if gt.ndim != 3 or gt.shape[2] != 2:
        raise ValueError(f"ground truth must have shape (H, W, 2), not {gt.shape}")
    return ~((gt[..., 0] == 2) & (gt[..., 1] == 0))
