"""The Middlebury flow colour coding (Baker et al., ``colorcode.cpp``).

Hue encodes direction and saturation encodes magnitude: zero flow is white,
flow of magnitude ``max_flow`` is the fully saturated wheel colour, and
pixels beyond ``max_flow`` are the wheel colour darkened by 0.75.  With ``u``
right and ``v`` down, flow to the right is red, down is yellow, left is
light blue and up is violet.  Unknown pixels are black.
"""

from __future__ import annotations

import numpy as np

from ridgeflow.golden.io.flo import unknown_mask

__all__ = ["COLOUR_WHEEL", "colour_wheel", "flow_to_rgb", "colour_wheel_legend"]

#: Number of wheel colours per segment, in order red-yellow, yellow-green,
#: green-cyan, cyan-blue, blue-magenta, magenta-red.
_SEGMENTS = (("RY", 15), ("YG", 6), ("GC", 4), ("CB", 11), ("BM", 13), ("MR", 6))


def colour_wheel() -> np.ndarray:
    """The 55-colour Middlebury wheel.

    Returns
    -------
    numpy.ndarray
        ``(55, 3)`` int array of RGB values, built with C integer division
        exactly as ``makecolorwheel()`` in the reference code.
    """
    rows = []
    n = dict(_SEGMENTS)
    rows += [(255, 255 * i // n["RY"], 0) for i in range(n["RY"])]
    rows += [(255 - 255 * i // n["YG"], 255, 0) for i in range(n["YG"])]
    rows += [(0, 255, 255 * i // n["GC"]) for i in range(n["GC"])]
    rows += [(0, 255 - 255 * i // n["CB"], 255) for i in range(n["CB"])]
    rows += [(255 * i // n["BM"], 0, 255) for i in range(n["BM"])]
    rows += [(255, 0, 255 - 255 * i // n["MR"]) for i in range(n["MR"])]
    return np.array(rows, dtype=np.int64)


#: The wheel as returned by :func:`colour_wheel` (read-only).
COLOUR_WHEEL = colour_wheel()
COLOUR_WHEEL.flags.writeable = False


def _compute_colour(fx: np.ndarray, fy: np.ndarray) -> np.ndarray:
    """Vectorised ``computeColor()`` on normalised flow; returns ``(..., 3)`` uint8 RGB."""
    ncols = len(COLOUR_WHEEL)
    rad = np.sqrt(fx * fx + fy * fy)
    a = np.arctan2(-fy, -fx) / np.pi
    fk = (a + 1.0) / 2.0 * (ncols - 1)
    k0 = fk.astype(np.int64)  # truncation, as (int) in C; fk >= 0
    k1 = (k0 + 1) % ncols
    f = (fk - k0)[..., None]
    col0 = COLOUR_WHEEL[k0] / 255.0
    col1 = COLOUR_WHEEL[k1] / 255.0
    col = (1.0 - f) * col0 + f * col1
    r = rad[..., None]
    col = np.where(r <= 1.0, 1.0 - r * (1.0 - col), col * 0.75)
    return (255.0 * col).astype(np.uint8)  # truncation, as (int) in C


def flow_to_rgb(flow: np.ndarray, max_flow: float | None = None) -> np.ndarray:
    """Colour-code a flow field.

    Parameters
    ----------
    flow : array_like
        ``(H, W, 2)`` array of ``(u, v)`` (u right, v down).
    max_flow : float, optional
        Magnitude shown fully saturated.  Default: the largest magnitude among
        the known, finite pixels, at least ``1e-9``.

    Returns
    -------
    numpy.ndarray
        ``(H, W, 3)`` uint8 RGB image; unknown pixels
        (:func:`ridgeflow.golden.io.flo.unknown_mask`) are black.

    Raises
    ------
    ValueError
        If ``flow`` is not ``(H, W, 2)`` or ``max_flow`` is not a positive
        finite number.
    """
    flow = np.asarray(flow, dtype=np.float64)
    if flow.ndim != 3 or flow.shape[2] != 2:
        raise ValueError(f"flow must have shape (H, W, 2), not {flow.shape}")
    unknown = unknown_mask(flow)
    u = np.where(unknown, 0.0, flow[..., 0])
    v = np.where(unknown, 0.0, flow[..., 1])
    if max_flow is None:
        rad = np.sqrt(u * u + v * v)
        max_flow = max(float(rad.max(initial=0.0)), 1e-9)
    else:
        max_flow = float(max_flow)
        if not (np.isfinite(max_flow) and max_flow > 0):
            raise ValueError(f"max_flow must be a positive finite number, not {max_flow!r}")
    rgb = _compute_colour(u / max_flow, v / max_flow)
    rgb[unknown] = 0
    return rgb


def colour_wheel_legend(size: int = 64,
                        background: tuple[int, int, int] = (255, 255, 255)) -> np.ndarray:
    """A picture of the colour coding, for documentation.

    Each pixel of the disc shows the colour of the flow vector pointing from
    the centre to it, the rim being ``max_flow``; so the right of the disc is
    red (flow to the right) and the bottom yellow (flow downwards).

    Parameters
    ----------
    size : int, optional
        Width and height in pixels; default 64.
    background : tuple of int, optional
        RGB colour outside the disc; default white.

    Returns
    -------
    numpy.ndarray
        ``(size, size, 3)`` uint8 RGB image.

    Raises
    ------
    ValueError
        If ``size`` is not a positive integer.
    """
    if isinstance(size, (bool, np.bool_)) or not isinstance(size, (int, np.integer)) or size < 1:
        raise ValueError(f"size must be a positive integer, not {size!r}")
    half = size / 2.0
    c = (np.arange(size) + 0.5 - half) / half
    fx, fy = np.meshgrid(c, c)
    rgb = _compute_colour(fx, fy)
    rgb[fx * fx + fy * fy > 1.0] = np.asarray(background, dtype=np.uint8)
    return rgb
