"""The frame store's lockstep stream, modelled with numpy arrays.

A frame store (:class:`ridgeflow.hdl.memory.frame_store.OnChipFrameStore`, or the
external stores of :mod:`ridgeflow.hdl.memory.axi_frame_store`) feeds each pixel of
the current frame together with the same pixel of the ``depth`` frames before it,
packed into one word: frame ``n - depth`` in the lowest ``width`` bits, the current
frame ``n`` in the highest.  Positions of frames before the first are 0 (a store
that was never written), which is what the hardware's start-up frames carry.
"""

from __future__ import annotations

import numpy as np

__all__ = ["lockstep_words"]


def lockstep_words(words, depth: int, width: int) -> list[np.ndarray]:
    """The store's output frames for input word frames ``words`` (each (H, W) integers
    of ``width`` bits): word frame ``n`` holds, per pixel, frames ``n - depth .. n``
    (oldest in the lowest bits), positions never written as 0.

    More than 64 bits per pixel come back as arrays of Python integers (``object``).
    """
    if depth < 0 or width < 1:
        raise ValueError(f"depth must be >= 0 and width >= 1, not {depth} and {width}")
    wide = (depth + 1) * width > 64
    out = []
    for n, cur in enumerate(words):
        dtype = object if wide else np.uint64
        acc = np.zeros(np.shape(cur), dtype)
        for k in range(depth + 1):
            src = n - depth + k
            if src >= 0:
                w = np.asarray(words[src]).astype(dtype)
                acc |= (w << (k * width)) if wide else (w << np.uint64(k * width))
        out.append(acc)
    return out
