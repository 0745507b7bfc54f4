"""Tests for ridgeflow.golden.io.flo (Middlebury .flo I/O)."""


import numpy as np
import pytest

from ridgeflow.golden.io.bundled import DATA_DIR
from ridgeflow.golden.io.flo import read_flo, unknown_mask, write_flo

DATA = DATA_DIR


def _random_flow(h=5, w=7, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(scale=3.0, size=(h, w, 2)).astype(np.float32)


def test_round_trip(tmp_path):
    flow = _random_flow()
    path = tmp_path / "sub" / "a.flo"  # parent created
    write_flo(path, flow)
    back = read_flo(path)
    assert back.dtype == np.float32 and back.shape == (5, 7, 2)
    np.testing.assert_array_equal(back, flow)
    assert back.flags.writeable


def test_layout_is_little_endian_row_major(tmp_path):
    flow = np.zeros((2, 3, 2), np.float32)
    flow[0, 1] = (1.5, -2.0)       # row 0, column 1
    flow[1, 2] = (7.0, 8.0)        # last pixel
    path = tmp_path / "b.flo"
    write_flo(path, flow)
    raw = path.read_bytes()
    assert raw[:4] == b"PIEH"
    assert np.frombuffer(raw[4:12], "<i4").tolist() == [3, 2]  # width, height
    body = np.frombuffer(raw[12:], "<f4")
    assert len(raw) == 12 + 2 * 3 * 2 * 4
    assert body[2:4].tolist() == [1.5, -2.0]
    assert body[-2:].tolist() == [7.0, 8.0]


def test_round_trip_float64_input(tmp_path):
    flow = _random_flow().astype(np.float64)
    write_flo(tmp_path / "c.flo", flow)
    np.testing.assert_array_equal(read_flo(tmp_path / "c.flo"), flow.astype(np.float32))


def test_bad_magic(tmp_path):
    path = tmp_path / "bad.flo"
    write_flo(path, _random_flow())
    raw = bytearray(path.read_bytes())
    raw[:4] = b"PIEG"
    path.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match=r"bad\.flo.*magic") as e:
        read_flo(path)
    assert "\n" not in str(e.value)


def test_truncated_body(tmp_path):
    path = tmp_path / "short.flo"
    write_flo(path, _random_flow())
    path.write_bytes(path.read_bytes()[:-4])
    with pytest.raises(ValueError, match=r"short\.flo.*truncated"):
        read_flo(path)


def test_truncated_header(tmp_path):
    path = tmp_path / "tiny.flo"
    path.write_bytes(b"PIEH\x03\x00")
    with pytest.raises(ValueError, match=r"tiny\.flo.*truncated"):
        read_flo(path)


def test_trailing_data(tmp_path):
    path = tmp_path / "long.flo"
    write_flo(path, _random_flow())
    path.write_bytes(path.read_bytes() + b"\0\0\0\0")
    with pytest.raises(ValueError, match=r"long\.flo.*trailing"):
        read_flo(path)


@pytest.mark.parametrize("w, h", [(-3, 4), (0, 4), (4, 0), (100000, 2), (2, 2**31 - 1)])
def test_absurd_sizes(tmp_path, w, h):
    path = tmp_path / "size.flo"
    path.write_bytes(b"PIEH" + np.array([w, h], "<i4").tobytes() + bytes(64))
    with pytest.raises(ValueError, match=r"size\.flo.*absurd .flo size"):
        read_flo(path)


def test_missing_file(tmp_path):
    path = tmp_path / "nowhere.flo"
    with pytest.raises(FileNotFoundError, match="nowhere.flo"):
        read_flo(path)


def test_write_rejects_bad_shape(tmp_path):
    with pytest.raises(ValueError, match=r"shape \(H, W, 2\)"):
        write_flo(tmp_path / "x.flo", np.zeros((4, 4, 3)))
    with pytest.raises(ValueError, match="out of range"):
        write_flo(tmp_path / "x.flo", np.zeros((0, 4, 2)))


def test_unknown_values_kept_and_masked(tmp_path):
    flow = _random_flow(3, 4)
    flow[0, 0] = (1e10, 0.0)
    flow[1, 2] = (0.5, -1.5e9)
    flow[2, 3] = (np.nan, 1.0)
    flow[2, 0] = (np.inf, 0.0)
    flow[2, 1] = (1e9, -1e9)      # exactly at the threshold: known
    path = tmp_path / "unk.flo"
    write_flo(path, flow)
    back = read_flo(path)
    assert back[0, 0, 0] == np.float32(1e10)
    assert back[1, 2, 1] == np.float32(-1.5e9)
    assert np.isnan(back[2, 3, 0]) and np.isinf(back[2, 0, 0])
    expected = np.zeros((3, 4), bool)
    expected[0, 0] = expected[1, 2] = expected[2, 3] = expected[2, 0] = True
    np.testing.assert_array_equal(unknown_mask(back), expected)


def test_unknown_mask_shape_check():
    with pytest.raises(ValueError, match=r"\(\.\.\., 2\)"):
        unknown_mask(np.zeros((3, 3)))


def test_bundled_yosemite_ground_truth():
    gt = read_flo(DATA / "yosemite" / "yos9_gt.flo")
    assert gt.shape == (252, 316, 2) and gt.dtype == np.float32
    assert not unknown_mask(gt).any()
    assert 3.0 < np.abs(gt).max() < 6.0
