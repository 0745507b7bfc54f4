"""Writing a file under a temporary name and renaming it into place.

Every file the tools write (``.flo``, ``.png``, ``.npy``, ``.json``, ``.csv``,
``.v``, animations) goes through :func:`atomic_path`: the data is written to
a hidden temporary file in the destination's directory, and only a complete
file is renamed (:func:`os.replace`, atomic on one file system) to the
destination.  An interrupted or failed write leaves the destination as it
was (absent, or the previous complete file) and removes the temporary file.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path

__all__ = ["atomic_path", "atomic_write", "write_atomic"]


def _temporary_name(path: Path) -> Path:
    """A new hidden name beside ``path`` that ends in ``path``'s suffix (writers such as
    OpenCV's pick the format from it): ``.NAME.<random>.part<suffix>``."""
    return path.with_name(f".{path.name}.{secrets.token_hex(4)}.part{path.suffix}")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """A temporary path to write ``path``'s content to; renamed to ``path`` on success.

    Parameters
    ----------
    path : str or os.PathLike
        The destination; missing parent directories are created.

    Yields
    ------
    pathlib.Path
        An empty file beside ``path`` (created with the usual permissions, the umask
        applied) whose name ends in ``path``'s suffix.  When the ``with`` block ends
        normally it replaces ``path``; when it raises (or is interrupted) it is removed
        and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        tmp = _temporary_name(path)
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:         # another writer drew the same name
            continue
        os.close(fd)
        break
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "wb", **open_options):
    """``open(path, mode)`` for writing, atomically (see :func:`atomic_path`).

    Parameters
    ----------
    path : str or os.PathLike
        The destination; missing parent directories are created.
    mode : str
        ``"wb"`` (default) or ``"w"`` (text; ``open_options`` such as ``newline``
        and ``encoding`` are passed on).

    Yields
    ------
    file object
        The open temporary file; closed, then renamed to ``path``, when the block ends
        normally.
    """
    if mode not in ("w", "wb", "wt"):
        raise ValueError(f"atomic_write writes a new file: mode 'w' or 'wb', not {mode!r}")
    with atomic_path(path) as tmp:
        with open(tmp, mode, **open_options) as f:
            yield f


def write_atomic(path: str | os.PathLike, data: bytes | str, encoding: str = "utf-8") -> None:
    """Write ``data`` (bytes, or text in ``encoding``) to ``path`` atomically
    (see :func:`atomic_path`)."""
    if isinstance(data, str):
        data = data.encode(encoding)
    with atomic_write(path, "wb") as f:
        f.write(data)
