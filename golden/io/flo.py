"""Middlebury ``.flo`` optical-flow files.

Layout (all little-endian):

======  =========  ==================================================
offset  type       content
======  =========  ==================================================
0       float32    magic ``202021.25`` (the bytes ``b"PIEH"``)
4       int32      width ``W``
8       int32      height ``H``
12      float32    ``H * W`` pairs ``(u, v)``, row by row, u first
======  =========  ==================================================

``u`` points right and ``v`` points down, in pixels per frame.  A component
whose magnitude exceeds ``1e9`` means "unknown"; such values are read and
written unchanged, and :func:`unknown_mask` finds them.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ridgeflow.golden.io.atomic import atomic_write

__all__ = ["FLO_MAGIC", "UNKNOWN_THRESH", "MAX_SIDE", "read_flo", "write_flo",
           "unknown_mask"]

#: The float32 magic number that opens every ``.flo`` file.
FLO_MAGIC = 202021.25
#: Flow components with ``abs(value) > UNKNOWN_THRESH`` mean "unknown".
UNKNOWN_THRESH = 1e9
#: Largest width or height accepted (the Middlebury reference code's limit).
MAX_SIDE = 99999

_MAGIC_BYTES = np.array([FLO_MAGIC], dtype="<f4").tobytes()  # b"PIEH"
_HEADER_BYTES = 12


def read_flo(path: str | os.PathLike) -> np.ndarray:
    """Read a Middlebury ``.flo`` file.

    Parameters
    ----------
    path : str or os.PathLike
        File to read.

    Returns
    -------
    numpy.ndarray
        Array of shape ``(H, W, 2)``, dtype float32, holding ``(u, v)`` per
        pixel.  Unknown values (``> 1e9``) are kept as stored.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist (other `OSError` subclasses for other
        access problems); the message names the path.
    ValueError
        If the magic number is wrong, the size fields are out of range
        (not in ``1 .. 99999``), or the file is shorter or longer than the
        header says.
    """
    path = Path(path)
    with open(path, "rb") as f:
        header = f.read(_HEADER_BYTES)
        if len(header) < _HEADER_BYTES:
            raise ValueError(f"{path}: truncated .flo file: {len(header)} bytes, "
                             f"shorter than the {_HEADER_BYTES}-byte header")
        if header[:4] != _MAGIC_BYTES:
            magic = float(np.frombuffer(header[:4], dtype="<f4")[0])
            raise ValueError(f"{path}: not a .flo file: magic is {magic!r} "
                             f"(bytes {header[:4]!r}), expected {FLO_MAGIC} ({_MAGIC_BYTES!r})")
        width, height = (int(n) for n in np.frombuffer(header[4:12], dtype="<i4"))
        if not (1 <= width <= MAX_SIDE and 1 <= height <= MAX_SIDE):
            raise ValueError(f"{path}: absurd .flo size {width}x{height} "
                             f"(width and height must be in 1..{MAX_SIDE})")
        n_bytes = width * height * 2 * 4
        data = f.read(n_bytes + 1)
    if len(data) < n_bytes:
        raise ValueError(f"{path}: truncated .flo file: {width}x{height} needs "
                         f"{_HEADER_BYTES + n_bytes} bytes, file has {_HEADER_BYTES + len(data)}")
    if len(data) > n_bytes:
        raise ValueError(f"{path}: trailing data after the {width}x{height} flow field "
                         f"(file is longer than {_HEADER_BYTES + n_bytes} bytes)")
    flow = np.frombuffer(data, dtype="<f4").reshape(height, width, 2)
    return flow.astype(np.float32)  # native byte order, writable copy


def write_flo(path: str | os.PathLike, flow: np.ndarray) -> None:
    """Write a flow field as a Middlebury ``.flo`` file.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; missing parent directories are created.  The file is written
        under a temporary name and renamed (:mod:`ridgeflow.golden.io.atomic`): an
        interrupted write leaves no partial file.
    flow : array_like
        Real array of shape ``(H, W, 2)`` with ``(u, v)`` per pixel; stored as
        float32 (unknown markers such as ``1e10`` and non-finite values are
        written unchanged).

    Raises
    ------
    ValueError
        If ``flow`` is not a real ``(H, W, 2)`` array with ``1 <= H, W <= 99999``.
    OSError
        If the file cannot be written.
    """
    path = Path(path)
    flow = np.asarray(flow)
    if flow.ndim != 3 or flow.shape[2] != 2:
        raise ValueError(f"cannot write {path}: flow must have shape (H, W, 2), "
                         f"not {flow.shape}")
    if not (np.issubdtype(flow.dtype, np.floating) or np.issubdtype(flow.dtype, np.integer)
            or flow.dtype == np.bool_):
        raise ValueError(f"cannot write {path}: flow must be real numbers, not {flow.dtype}")
    height, width = flow.shape[:2]
    if not (1 <= width <= MAX_SIDE and 1 <= height <= MAX_SIDE):
        raise ValueError(f"cannot write {path}: size {width}x{height} is out of range "
                         f"(width and height must be in 1..{MAX_SIDE})")
    header = _MAGIC_BYTES + np.array([width, height], dtype="<i4").tobytes()
    with np.errstate(over="ignore", invalid="ignore"):
        body = np.ascontiguousarray(flow, dtype="<f4").tobytes()
    with atomic_write(path) as f:
        f.write(header)
        f.write(body)


def unknown_mask(flow: np.ndarray) -> np.ndarray:
    """Pixels whose flow is unknown.

    Parameters
    ----------
    flow : array_like
        Array of shape ``(..., 2)`` holding ``(u, v)``.

    Returns
    -------
    numpy.ndarray
        Boolean array of shape ``flow.shape[:-1]``: True where ``|u| > 1e9``,
        ``|v| > 1e9``, or either component is not finite.

    Raises
    ------
    ValueError
        If the last axis of ``flow`` is not of length 2.
    """
    flow = np.asarray(flow)
    if flow.ndim < 1 or flow.shape[-1] != 2:
        raise ValueError(f"flow must have shape (..., 2), not {flow.shape}")
    u = flow[..., 0]
    v = flow[..., 1]
    with np.errstate(invalid="ignore"):
        return ~(np.isfinite(u) & np.isfinite(v)
                 & (np.abs(u) <= UNKNOWN_THRESH) & (np.abs(v) <= UNKNOWN_THRESH))
