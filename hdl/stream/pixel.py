"""Pixel stream payloads.

A *pixel stream* carries one pixel per transfer, in row-major order, with two
frame markers travelling alongside the data:

``sof``
    Start of frame: set on the first pixel of a frame (row 0, column 0).
``eol``
    End of line: set on the last pixel of every row (column ``width - 1``).

Rows follow each other without gaps in the flag sequence (there is no
horizontal blanking in a stream; gaps are expressed only by ``valid`` being
low).  At an exported Verilog top, ``sof`` maps to AXI4-Stream ``TUSER`` and
``eol`` to ``TLAST`` (the Xilinx video convention).
"""

from amaranth.hdl import Shape
from amaranth.lib import data, stream

__all__ = ["pixel_layout", "pixel_signature", "is_pixel_layout"]


def pixel_layout(data_shape):
    """Return the payload layout of a pixel stream.

    Parameters
    ----------
    data_shape : shape-like
        Shape of the pixel data.  May be a plain integer shape (``signed(8)``,
        ``unsigned(8)``) or itself a layout (for example a
        :class:`~amaranth.lib.data.StructLayout` of three ``signed(8)`` fields,
        or an :class:`~amaranth.lib.data.ArrayLayout` holding a window).

    Returns
    -------
    :class:`~amaranth.lib.data.StructLayout`
        ``{"data": data_shape, "sof": 1, "eol": 1}``.

    Raises
    ------
    TypeError
        If ``data_shape`` is not shape-like.
    """
    try:
        Shape.cast(data_shape)
    except TypeError as e:
        raise TypeError(f"Pixel data shape must be a shape-like object, not {data_shape!r}") from e
    return data.StructLayout({"data": data_shape, "sof": 1, "eol": 1})


def pixel_signature(data_shape, **kwargs):
    """Return ``stream.Signature(pixel_layout(data_shape), **kwargs)``.

    Use ``In(pixel_signature(...))`` for an input stream and
    ``Out(pixel_signature(...))`` for an output stream.
    """
    return stream.Signature(pixel_layout(data_shape), **kwargs)


def is_pixel_layout(layout):
    """Whether ``layout`` is a struct layout with ``data``, ``sof`` and ``eol`` fields."""
    if not isinstance(layout, data.StructLayout):
        return False
    fields = layout.members
    return (set(fields) == {"data", "sof", "eol"}
            and Shape.cast(fields["sof"]).width == 1
            and Shape.cast(fields["eol"]).width == 1)
