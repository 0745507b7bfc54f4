"""Bytes per input pixel at the frame stores' memory port, from a configuration.

The sensor keeps what the flow core needs from earlier frames in external
frame stores (:mod:`ridgeflow.hdl.memory.axi_frame_store`): the raw frames
DER reads besides the current one, and the derivative sets OFC reads besides
the newest (which comes straight from DER).  Per input pixel the port carries

- reads: one word of every stored raw frame and of every stored derivative set;
- writes: the current raw frame's pixel (when any raw frame is stored) and the
  newest derivative set (when any derivative set is stored).

Word sizes are those of the store's slots: a raw pixel is 1 byte; a derivative
set is its three derivatives packed (``3 x`` the derivative's bits) and padded
to a power-of-two number of bytes, so that pixels never straddle a bus beat
(3 signed bytes -> 4 bytes).  ``paper`` and ``improved``: 4 frames and 2 sets
stored, 4 + 2 x 4 = 12 bytes read and 1 + 4 = 5 written, 17 bytes per pixel.
The obstacle detector's history store is not part of the flow core and is not
counted.
"""

from __future__ import annotations

__all__ = ["PIXEL_BYTES", "derivative_set_bytes", "memory_port_bytes"]

#: Bytes of one stored raw pixel.
PIXEL_BYTES = 1


def derivative_set_bytes(cfg) -> int:
    """Bytes of one stored derivative set: ``3 x`` the derivative's bits, in whole
    bytes, rounded up to a power of two (24 bits -> 4 bytes)."""
    bits = 3 * cfg.intervals["derivative"].bits
    nbytes = -(-bits // 8)
    word = 1
    while word < nbytes:
        word *= 2
    return word


def memory_port_bytes(cfg) -> dict:
    """Frame-store traffic per input pixel of configuration ``cfg``.

    Returns
    -------
    dict
        ``stored_frames`` (raw frames DER reads besides the current one),
        ``stored_derivative_sets`` (sets OFC reads besides the newest),
        ``frame_bytes``, ``derivative_set_bytes`` (word sizes), ``read_bytes``,
        ``written_bytes`` and ``bytes_per_pixel`` (their sum).
    """
    frames = cfg.frames_needed - cfg.derivative_sets
    sets = cfg.derivative_sets - 1
    set_bytes = derivative_set_bytes(cfg)
    read = frames * PIXEL_BYTES + sets * set_bytes
    written = (PIXEL_BYTES if frames else 0) + (set_bytes if sets else 0)
    return {"stored_frames": frames, "stored_derivative_sets": sets,
            "frame_bytes": PIXEL_BYTES, "derivative_set_bytes": set_bytes,
            "read_bytes": read, "written_bytes": written,
            "bytes_per_pixel": read + written}
