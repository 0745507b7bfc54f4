"""Pack and unpack stream payload data to and from raw integer words.

Every backend moves a pixel's ``data`` as one unsigned integer: the bits of
the data's Amaranth shape, LSB first (for a struct, its first field in the
lowest bits, as :mod:`amaranth.lib.data` lays it out).  At the exported
Verilog top this word is TDATA.  :func:`fields` describes a layout as
``{name: (offset, width, signed)}`` with nested names joined by ``.`` (array
elements as ``name.0``), so numpy code can pack and unpack whole frames.
"""

from __future__ import annotations

import numpy as np
from amaranth.hdl import Shape
from amaranth.lib import data

__all__ = ["fields", "data_width", "pack", "unpack"]


def fields(shape, prefix="", offset=0) -> dict:
    """Leaf fields of a shape: ``{name: (offset, width, signed)}``."""
    if isinstance(shape, data.Layout):
        out = {}
        if isinstance(shape, data.ArrayLayout):
            items = [(str(i), shape.elem_shape, i * Shape.cast(shape.elem_shape).width)
                     for i in range(shape.length)]
        else:
            items = [(name, f.shape, f.offset) for name, f in shape]
        for name, sub, off in items:
            key = f"{prefix}.{name}" if prefix else name
            out.update(fields(sub, key, offset + off))
        return out
    s = Shape.cast(shape)
    return {prefix or "value": (offset, s.width, s.signed)}


def data_width(shape) -> int:
    return Shape.cast(shape).width


def pack(values: dict, shape) -> np.ndarray:
    """Words (uint64) from ``{field: integer array}``; every field must be given."""
    fs = fields(shape)
    if data_width(shape) > 64:
        raise ValueError(f"payload of {data_width(shape)} bits does not fit a 64-bit word")
    missing = set(fs) - set(values)
    if missing:
        raise ValueError(f"missing fields: {', '.join(sorted(missing))}")
    out = None
    for name, (off, width, signed) in fs.items():
        v = np.asarray(values[name]).astype(np.int64)
        lo, hi = (-(1 << (width - 1)), (1 << (width - 1)) - 1) if signed else (0, (1 << width) - 1)
        if v.size and (v.min() < lo or v.max() > hi):
            raise ValueError(f"field {name} out of range [{lo}, {hi}]")
        w = (v.astype(np.uint64) & np.uint64((1 << width) - 1)) << np.uint64(off)
        out = w if out is None else out | w
    return out


def unpack(words, shape) -> dict:
    """``{field: int64 array}`` from words (sign-extending signed fields)."""
    words = np.asarray(words, dtype=np.uint64)
    out = {}
    for name, (off, width, signed) in fields(shape).items():
        v = ((words >> np.uint64(off)) & np.uint64((1 << width) - 1)).astype(np.int64)
        if signed:
            v = np.where(v >= (1 << (width - 1)), v - (1 << width), v)
        out[name] = v
    return out
