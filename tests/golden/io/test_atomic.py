"""Files written under a temporary name and renamed: a failed or interrupted write leaves
the destination as it was and no temporary file."""

import os
import stat

import numpy as np
import pytest

from ridgeflow.golden.io import atomic
from ridgeflow.golden.io.atomic import atomic_path, atomic_write, write_atomic
from ridgeflow.golden.io.flo import read_flo, write_flo
from ridgeflow.golden.io.images import load_grey, save_grey_png


def _leftovers(folder):
    return [p.name for p in folder.iterdir() if ".part" in p.name]


def test_a_complete_write_replaces_the_file(tmp_path):
    path = tmp_path / "sub" / "a.json"
    write_atomic(path, "{}")
    write_atomic(path, '{"x": 1}')
    assert path.read_text() == '{"x": 1}'
    assert _leftovers(path.parent) == []


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_write(path, "w") as f:
            f.write("half of the new")
            raise RuntimeError("disk full")
    assert path.read_text() == "old"
    assert _leftovers(tmp_path) == []


def test_an_interrupted_write_leaves_no_file(tmp_path):
    path = tmp_path / "a.flo"
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(path) as tmp:
            tmp.write_bytes(b"PIEH")
            raise KeyboardInterrupt
    assert not path.exists() and _leftovers(tmp_path) == []


def test_the_temporary_name_keeps_the_suffix_and_is_hidden(tmp_path):
    with atomic_path(tmp_path / "overlay.gif") as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".overlay.gif.")
        assert tmp.suffix == ".gif" and tmp.exists()
        tmp.write_bytes(b"GIF89a")
    assert (tmp_path / "overlay.gif").read_bytes() == b"GIF89a"


def test_permissions_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        write_atomic(tmp_path / "a.bin", b"x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.bin").stat().st_mode) == 0o640


def test_text_mode_only_for_new_files(tmp_path):
    with pytest.raises(ValueError, match="mode 'w' or 'wb'"):
        with atomic_write(tmp_path / "a.txt", "a"):
            pass


def test_flo_and_png_writers_are_atomic(tmp_path, monkeypatch):
    flow = np.ones((4, 5, 2), np.float32)
    write_flo(tmp_path / "f.flo", flow)
    save_grey_png(tmp_path / "f.png", np.full((4, 5), 7, np.uint8))

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(atomic.os, "replace", broken_replace)
    with pytest.raises(OSError):
        write_flo(tmp_path / "f.flo", 2 * flow)
    with pytest.raises(OSError):
        save_grey_png(tmp_path / "f.png", np.zeros((4, 5), np.uint8))
    monkeypatch.undo()
    assert np.array_equal(read_flo(tmp_path / "f.flo"), flow)
    assert (load_grey(tmp_path / "f.png") == 7).all()
    assert _leftovers(tmp_path) == []
