# amaranth: UnusedElaboratable=no
import pytest
from amaranth.hdl import signed, unsigned
from amaranth.lib import data, stream

from ridgeflow.hdl.stream.pixel import is_pixel_layout, pixel_layout, pixel_signature


def test_layout_fields():
    layout = pixel_layout(unsigned(8))
    assert isinstance(layout, data.StructLayout)
    assert layout.members == {"data": unsigned(8), "sof": 1, "eol": 1}
    assert layout.size == 10
    assert is_pixel_layout(layout)


def test_struct_data():
    rgb = data.StructLayout({"x": signed(8), "y": signed(8), "t": signed(8)})
    layout = pixel_layout(rgb)
    assert layout.members["data"] is rgb
    assert layout.size == 26
    assert not is_pixel_layout(rgb)


def test_signature():
    sig = pixel_signature(signed(9))
    assert sig == stream.Signature(pixel_layout(signed(9)))
    assert pixel_signature(signed(9), always_ready=True).always_ready


def test_bad_shape():
    with pytest.raises(TypeError,
                       match=r"^Pixel data shape must be a shape-like object, not 'x'$"):
        pixel_layout("x")
