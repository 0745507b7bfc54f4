"""Tests for ridgeflow.golden.io.images (frame and video loading)."""

import random
from pathlib import Path

import cv2
import numpy as np
import pytest

from ridgeflow.golden.io.bundled import DATA_DIR
from ridgeflow.golden.io.images import (list_frames, load_grey, load_sequence, natural_key,
                           save_grey_png, save_rgb_png)

DATA = DATA_DIR


def _sorted(names):
    return sorted(names, key=natural_key)


# --- natural_key ---------------------------------------------------------------

def test_natural_key_negative_numbers():
    names = ["rubic.10.bmp", "rubic.2.bmp", "rubic.0.bmp", "rubic.-1.bmp"]
    assert _sorted(names) == ["rubic.-1.bmp", "rubic.0.bmp", "rubic.2.bmp", "rubic.10.bmp"]


def test_natural_key_dash_after_letter_is_separator():
    assert natural_key("frame-3.png")[0] == ("frame-", 3, ".png")
    assert natural_key("a_-3.png")[0] == ("a_", -3, ".png")
    assert natural_key("-2.png")[0] == ("", -2, ".png")
    assert natural_key("x1-2")[0] == ("x", 1, "-", 2, "")
    assert _sorted(["frame-10", "frame-3", "frame-1"]) == ["frame-1", "frame-3", "frame-10"]


def test_natural_key_text_and_ties():
    names = ["B2", "a10", "a2", "a02", "b1", "a"]
    assert _sorted(names) == ["a", "a02", "a2", "a10", "b1", "B2"]
    assert natural_key("dir/yos10.tif") == natural_key("yos10.tif")


def test_bundled_rubic_order():
    frames = list_frames(DATA / "rubic")
    assert [p.name for p in frames] == [f"rubic.{i}.bmp" for i in range(-1, 20)]
    shuffled = [p.name for p in frames]
    random.Random(1).shuffle(shuffled)
    assert _sorted(shuffled) == [f"rubic.{i}.bmp" for i in range(-1, 20)]


def test_list_frames_filters_and_sorts(tmp_path):
    for name in ["f10.PNG", "f9.jpeg", "f1.TIF", "notes.txt", "f2.pgm", "f3.ppm", "f4.bmp",
                 "f5.jpg", "f6.tiff", "f7.gif"]:
        (tmp_path / name).write_bytes(b"")
    (tmp_path / "f0.png").mkdir()  # a directory, not a frame
    assert [p.name for p in list_frames(tmp_path)] == [
        "f1.TIF", "f2.pgm", "f3.ppm", "f4.bmp", "f5.jpg", "f6.tiff", "f9.jpeg", "f10.PNG"]


def test_list_frames_missing_dir(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        list_frames(tmp_path / "nope")


# --- load_grey ----------------------------------------------------------------

def test_load_yosemite():
    img = load_grey(DATA / "yosemite" / "yos9.tif")
    assert img.shape == (252, 316) and img.dtype == np.uint8
    assert img.std() > 10


def test_load_translating_tree():
    frames, names = load_sequence(DATA / "translating_tree")
    assert len(frames) == 40  # README.txt is not a frame
    assert names[0] == "ImgFrame00000.pgm" and names[-1] == "ImgFrame00039.pgm"
    assert all(f.shape == (150, 150) and f.dtype == np.uint8 for f in frames)
    # The tree translates: consecutive frames differ.
    assert np.any(frames[0] != frames[1])


def _bmp_palette_and_indices(path):
    raw = Path(path).read_bytes()
    offset = int.from_bytes(raw[10:14], "little")
    header = int.from_bytes(raw[14:18], "little")
    width = int.from_bytes(raw[18:22], "little", signed=True)
    height = int.from_bytes(raw[22:26], "little", signed=True)
    assert int.from_bytes(raw[28:30], "little") == 8
    palette = np.frombuffer(raw[14 + header:offset], np.uint8).reshape(-1, 4)[:, :3]  # BGR
    stride = (width + 3) // 4 * 4
    rows = np.frombuffer(raw[offset:offset + stride * abs(height)], np.uint8)
    idx = rows.reshape(abs(height), stride)[:, :width]
    if height > 0:
        idx = idx[::-1]  # bottom-up
    return palette, idx


def test_rubic_palette_bmp_to_grey():
    path = DATA / "rubic" / "rubic.0.bmp"
    img = load_grey(path)
    assert img.shape == (240, 256) and img.dtype == np.uint8
    palette, idx = _bmp_palette_and_indices(path)
    lut = cv2.cvtColor(palette[None], cv2.COLOR_BGR2GRAY)[0]
    np.testing.assert_array_equal(img, lut[idx])
    assert np.any(img != idx)  # the palette is applied, not the raw indices


def _write_colour_palette_bmp(path, idx, palette_bgr):
    h, w = idx.shape
    stride = (w + 3) // 4 * 4
    pixels = np.zeros((h, stride), np.uint8)
    pixels[:, :w] = idx[::-1]
    pal = np.zeros((256, 4), np.uint8)
    pal[:len(palette_bgr), :3] = palette_bgr
    offset = 14 + 40 + 1024
    info = (np.array([40, w, h], "<i4").tobytes() + np.array([1, 8], "<u2").tobytes()
            + np.array([0, pixels.size, 2835, 2835, 256, 0], "<i4").tobytes())
    head = b"BM" + np.array([offset + pixels.size, 0, offset], "<u4").tobytes()  # size, reserved, offset
    Path(path).write_bytes(head + info + pal.tobytes() + pixels.tobytes())


def test_colour_palette_bmp_to_grey(tmp_path):
    palette = np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [10, 200, 90]], np.uint8)  # BGR
    idx = np.array([[0, 1, 2, 3, 0], [3, 2, 1, 0, 1], [1, 1, 3, 3, 2]], np.uint8)
    path = tmp_path / "pal.bmp"
    _write_colour_palette_bmp(path, idx, palette)
    img = load_grey(path)
    expected = cv2.cvtColor(palette[None], cv2.COLOR_BGR2GRAY)[0][idx]
    np.testing.assert_array_equal(img, expected)
    assert expected.tolist()[0][:3] == [29, 150, 76]  # 0.114 B, 0.587 G, 0.299 R


def test_colour_png_to_grey(tmp_path):
    rgb = np.zeros((4, 6, 3), np.uint8)
    rgb[..., 0] = 200
    rgb[1, :, 1] = 255
    path = tmp_path / "rgb" / "c.png"
    save_rgb_png(path, rgb)
    img = load_grey(path)
    r, g, b = (rgb[..., i].astype(float) for i in range(3))
    np.testing.assert_allclose(img, 0.299 * r + 0.587 * g + 0.114 * b, atol=0.51)
    assert img[0, 0] == 60 and img[1, 0] == 209  # 59.8 + 149.685


def test_sixteen_bit_scaled(tmp_path):
    values = np.array([[0, 257, 128 * 257, 65535], [100, 1000, 40000, 65000]], np.uint16)
    path = tmp_path / "deep.png"
    assert cv2.imwrite(str(path), values)
    img = load_grey(path)
    assert img.dtype == np.uint8
    np.testing.assert_array_equal(img, np.round(values / 257.0).astype(np.uint8))
    assert img[0].tolist() == [0, 1, 128, 255]


def test_grey_png_round_trip(tmp_path):
    img = np.arange(60, dtype=np.uint8).reshape(6, 10) * 4
    path = tmp_path / "a" / "b" / "g.png"
    save_grey_png(path, img)
    np.testing.assert_array_equal(load_grey(path), img)
    with pytest.raises(ValueError, match="uint8"):
        save_grey_png(tmp_path / "x.png", img.astype(np.float32))
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        save_rgb_png(tmp_path / "x.png", img)


def test_unreadable_image(tmp_path):
    path = tmp_path / "junk.png"
    path.write_bytes(b"this is not a png")
    with pytest.raises(ValueError, match=f"^cannot read image: {path}$"):
        load_grey(path)
    with pytest.raises(FileNotFoundError, match="missing.png"):
        load_grey(tmp_path / "missing.png")


# --- load_sequence -------------------------------------------------------------

def test_yosemite_sequence_slice():
    frames, names = load_sequence(DATA / "yosemite", start=4, stop=11)
    assert names == [f"yos{i}.tif" for i in range(6, 13)]  # yos6..yos12
    assert all(f.shape == (252, 316) for f in frames)
    assert names[3] == "yos9.tif"
    np.testing.assert_array_equal(frames[3], load_grey(DATA / "yosemite" / "yos9.tif"))


def test_mismatched_sizes(tmp_path):
    save_grey_png(tmp_path / "first.png", np.zeros((252, 316), np.uint8))
    save_grey_png(tmp_path / "second.png", np.zeros((80, 100), np.uint8))
    with pytest.raises(ValueError,
                       match=r"^frame second\.png is 100x80, expected 316x252 like first\.png$"):
        load_sequence(tmp_path)


def test_empty_and_missing(tmp_path):
    (tmp_path / "readme.txt").write_text("no frames here")
    with pytest.raises(ValueError, match="no image frames"):
        load_sequence(tmp_path)
    with pytest.raises(ValueError, match="no such frame directory or video"):
        load_sequence(tmp_path / "absent")
    save_grey_png(tmp_path / "f1.png", np.zeros((4, 4), np.uint8))
    with pytest.raises(ValueError, match="between start=5"):
        load_sequence(tmp_path, start=5)


def _write_avi(path, n, w=64, h=48):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (w, h))
    assert writer.isOpened()
    levels = [30 + 40 * i for i in range(n)]
    for level in levels:
        frame = np.full((h, w, 3), level, np.uint8)
        frame[: h // 2, : w // 2] = (255 - level, level // 2, level)  # colour patch, BGR
        writer.write(frame)
    writer.release()
    return levels


def test_video_round_trip(tmp_path):
    path = tmp_path / "clip.avi"
    levels = _write_avi(path, 5)
    frames, names = load_sequence(path)
    assert names == [f"clip_{i:05d}" for i in range(5)]
    assert all(f.shape == (48, 64) and f.dtype == np.uint8 for f in frames)
    for f, level in zip(frames, levels):
        assert abs(float(np.median(f[24:, 32:])) - level) <= 3  # grey quadrant, lossy codec

    frames, names = load_sequence(path, start=1, stop=3)
    assert names == ["clip_00001", "clip_00002"]
    assert abs(float(np.median(frames[0][24:, 32:])) - levels[1]) <= 3
    _, names = load_sequence(path, start=-2)
    assert names == ["clip_00003", "clip_00004"]


def test_video_errors(tmp_path):
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"not a video at all" * 10)
    with pytest.raises(ValueError, match="bad.mp4"):
        load_sequence(bad)
    path = tmp_path / "clip.avi"
    _write_avi(path, 2)
    with pytest.raises(ValueError, match="between start=3"):
        load_sequence(path, start=3, stop=5)
