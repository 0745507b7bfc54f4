"""Loading image sequences (frame directories or video files) as 8-bit grey.

Every frame the golden models see is a ``(H, W)`` uint8 array.  Colour and
palette images are converted with OpenCV's standard BGR-to-grey conversion
(``0.299 R + 0.587 G + 0.114 B``); 16-bit images are scaled to 8 bits by
``round(x / 257)``, which maps 0..65535 linearly onto 0..255.
"""

from __future__ import annotations

import contextlib
import operator
import os
import re
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

from ridgeflow.golden.io.atomic import write_atomic

__all__ = ["IMAGE_EXTENSIONS", "natural_key", "list_frames", "load_grey",
           "load_sequence", "save_grey_png", "save_rgb_png"]

#: File extensions (lower case) that :func:`list_frames` treats as frames.
IMAGE_EXTENSIONS = frozenset({".tif", ".tiff", ".png", ".pgm", ".ppm", ".bmp",
                              ".jpg", ".jpeg"})

_NUMBER = re.compile(r"-?[0-9]+")


def natural_key(name: str | os.PathLike) -> tuple:
    """Sort key that orders file names by the integers in them.

    The name is split into alternating text and integer parts, so that
    ``"rubic.-1.bmp" < "rubic.0.bmp" < "rubic.2.bmp" < "rubic.10.bmp"``.
    A ``'-'`` is a minus sign only when it directly precedes digits and
    follows a non-alphanumeric character (or the start of the name), as the
    ``'.'`` in ``"rubic.-1"``; after a letter or digit it is a separator, so
    ``"frame-3"`` holds the number 3.  Text parts compare case-insensitively;
    names that compare equal that way (``"a01"`` and ``"a1"``) are ordered by
    the name itself, so the order is total and deterministic.

    Parameters
    ----------
    name : str or os.PathLike
        File name; for a path only the final component is used.

    Returns
    -------
    tuple
        ``((text0, int0, text1, int1, ..., textN), name)``: the key.
    """
    name = os.fspath(name)
    name = os.path.basename(name) or name
    parts: list = []
    text_start = 0
    for m in _NUMBER.finditer(name):
        start = m.start()
        digits = m.group()
        if digits.startswith("-"):
            before = name[start - 1] if start > 0 else ""
            if before.isalnum():
                # A separator, not a sign: it belongs to the text part.
                start += 1
                digits = digits[1:]
        parts.append(name[text_start:start].casefold())
        parts.append(int(digits))
        text_start = m.end()
    parts.append(name[text_start:].casefold())
    return tuple(parts), name


def list_frames(directory: str | os.PathLike) -> list[Path]:
    """Image files in a directory, in natural order.

    Parameters
    ----------
    directory : str or os.PathLike
        Directory to scan (not recursively).

    Returns
    -------
    list of pathlib.Path
        Regular files whose extension (case-insensitive) is one of
        :data:`IMAGE_EXTENSIONS`, sorted by :func:`natural_key` of the file
        name.  Empty if there are none.

    Raises
    ------
    ValueError
        If ``directory`` does not exist or is not a directory.
    """
    directory = Path(directory)
    if not directory.exists():
        raise ValueError(f"frame directory does not exist: {directory}")
    if not directory.is_dir():
        raise ValueError(f"not a directory: {directory}")
    frames = [p for p in directory.iterdir()
              if p.suffix.lower() in IMAGE_EXTENSIONS and p.is_file()]
    return sorted(frames, key=lambda p: natural_key(p.name))


def _to_grey(img: np.ndarray) -> np.ndarray:
    """Convert an OpenCV (BGR / BGRA / grey, 8- or 16-bit) image to grey uint8."""
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 3:
        code = {3: cv2.COLOR_BGR2GRAY, 4: cv2.COLOR_BGRA2GRAY}.get(img.shape[2])
        if code is None:
            raise ValueError(f"unsupported number of channels: {img.shape[2]}")
        img = cv2.cvtColor(img, code)
    elif img.ndim != 2:
        raise ValueError(f"unsupported image shape {img.shape}")
    if img.dtype == np.uint8:
        return img
    if img.dtype == np.uint16:
        return ((img.astype(np.uint32) + 128) // 257).astype(np.uint8)
    raise ValueError(f"unsupported image depth {img.dtype} (8- or 16-bit integers only)")


def load_grey(path: str | os.PathLike) -> np.ndarray:
    """Read one image as 8-bit grey.

    Parameters
    ----------
    path : str or os.PathLike
        Image file in any format OpenCV reads.

    Returns
    -------
    numpy.ndarray
        ``(H, W)`` uint8.  Colour and palette images are converted with
        OpenCV's standard conversion (alpha is ignored); 16-bit images are
        scaled by ``round(x / 257)``; EXIF orientation is applied.

    Raises
    ------
    FileNotFoundError
        If ``path`` is not an existing file.
    ValueError
        ``"cannot read image: PATH"`` if OpenCV cannot decode it, or if its
        depth is not 8 or 16 bits.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such image file: {path}")
    img = cv2.imread(str(path), cv2.IMREAD_ANYDEPTH | cv2.IMREAD_ANYCOLOR)
    if img is None:
        raise ValueError(f"cannot read image: {path}")
    try:
        return _to_grey(img)
    except ValueError as e:
        raise ValueError(f"cannot read image: {path}: {e}") from None


def _check_bounds(start, stop) -> tuple[int | None, int | None]:
    return (None if start is None else operator.index(start),
            None if stop is None else operator.index(stop))


def _load_directory(directory: Path, start, stop) -> tuple[list[np.ndarray], list[str]]:
    paths = list_frames(directory)
    if not paths:
        raise ValueError(f"no image frames in {directory} (looked for "
                         f"{', '.join(sorted(IMAGE_EXTENSIONS))})")
    paths = paths[start:stop]
    if not paths:
        raise ValueError(f"no frames in {directory} between start={start} and stop={stop}")
    return [load_grey(p) for p in paths], [p.name for p in paths]


@contextlib.contextmanager
def _native_stderr_held():
    """File descriptor 2 redirected to a temporary file while the block runs: what
    FFmpeg and OpenCV print from C (``moov atom not found``, ``[ WARN:0@...]``) cannot
    reach the terminal.  Yields a list that receives the text printed, as one string,
    when the block ends."""
    held: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):       # no fd 2 to hold: nothing to keep apart
        yield held
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield held
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            held.append(tmp.read().decode(errors="replace"))


def _decoder_reason(text: str) -> str:
    """The last message of the decoder's own output, without its ``[... @ 0x...]``
    prefix ("" when it printed nothing)."""
    lines = [re.sub(r"^(\[[^]]*\]\s*)+", "", ln).strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    return lines[-1] if lines else ""


def _load_video(video: Path, start, stop) -> tuple[list[np.ndarray], list[str]]:
    with _native_stderr_held() as held:
        try:
            return _read_video(video, start, stop)
        except ValueError as exc:
            failure = exc
    reason = _decoder_reason(held[0]) if held else ""
    raise ValueError(f"{failure}{f' ({reason})' if reason else ''}") from None


def _read_video(video: Path, start, stop) -> tuple[list[np.ndarray], list[str]]:
    cap = cv2.VideoCapture(str(video))
    try:
        if not cap.isOpened():
            raise ValueError(f"cannot open video: {video}")
        # Negative bounds count from the end, which is unknown until read.
        streaming = (start is None or start >= 0) and (stop is None or stop >= 0)
        first = (start or 0) if streaming else 0
        frames: list[np.ndarray] = []
        names: list[str] = []
        index = 0
        while not (streaming and stop is not None and index >= stop):
            ok, img = cap.read()
            if not ok or img is None:
                break
            if index >= first:
                frames.append(_to_grey(img))
                names.append(f"{video.stem}_{index:05d}")
            index += 1
    finally:
        cap.release()
    if index == 0:
        raise ValueError(f"video yields no frames: {video}")
    if not streaming:
        frames, names = frames[start:stop], names[start:stop]
    if not frames:
        raise ValueError(f"no frames in {video} between start={start} and stop={stop} "
                         f"({index} frames read)")
    return frames, names


def load_sequence(dir_or_video: str | os.PathLike, start: int | None = None,
                  stop: int | None = None) -> tuple[list[np.ndarray], list[str]]:
    """Load a frame sequence as 8-bit grey images.

    Parameters
    ----------
    dir_or_video : str or os.PathLike
        A directory of image frames (see :func:`list_frames`) or a video file
        readable by ``cv2.VideoCapture`` (mp4, avi, mkv, mov, ...).
    start, stop : int, optional
        Slice ``[start:stop]`` of the frame list (Python slice semantics,
        negative values allowed), applied before loading.

    Returns
    -------
    frames : list of numpy.ndarray
        ``(H, W)`` uint8 frames, all the same size.
    names : list of str
        The frame file names; for a video, ``"<videostem>_%05d"`` with the
        frame's index in the video.  What the video decoder prints from C while
        the video is read is held back from the terminal; when the video cannot
        be read, its last message ends the error's text.

    Raises
    ------
    ValueError
        If the path does not exist, a directory holds no frames, a video
        cannot be opened or yields no frames, the slice is empty, or the
        frames differ in size (``"frame NAME is WxH, expected WxH like FIRST"``).
    """
    path = Path(dir_or_video)
    start, stop = _check_bounds(start, stop)
    if path.is_dir():
        frames, names = _load_directory(path, start, stop)
    elif path.is_file():
        frames, names = _load_video(path, start, stop)
    else:
        raise ValueError(f"no such frame directory or video file: {path}")
    h0, w0 = frames[0].shape
    for img, name in zip(frames, names):
        h, w = img.shape
        if (h, w) != (h0, w0):
            raise ValueError(f"frame {name} is {w}x{h}, expected {w0}x{h0} like {names[0]}")
    return frames, names


def _write_png(path: Path, img: np.ndarray) -> None:
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise OSError(f"cannot encode PNG for {path}")
    write_atomic(path, buf.tobytes())


def save_grey_png(path: str | os.PathLike, img: np.ndarray) -> None:
    """Save an 8-bit grey image as PNG.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; missing parent directories are created; written under a
        temporary name and renamed (:mod:`ridgeflow.golden.io.atomic`).
    img : numpy.ndarray
        ``(H, W)`` (or ``(H, W, 1)``) uint8 array.

    Raises
    ------
    ValueError
        If ``img`` is not a uint8 ``(H, W)`` array.
    """
    path = Path(path)
    img = np.asarray(img)
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim != 2 or img.dtype != np.uint8 or img.size == 0:
        raise ValueError(f"cannot save {path}: expected a non-empty (H, W) uint8 image, "
                         f"got shape {img.shape} dtype {img.dtype}")
    _write_png(path, np.ascontiguousarray(img))


def save_rgb_png(path: str | os.PathLike, rgb: np.ndarray) -> None:
    """Save an 8-bit RGB image as PNG.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; missing parent directories are created; written under a
        temporary name and renamed (:mod:`ridgeflow.golden.io.atomic`).
    rgb : numpy.ndarray
        ``(H, W, 3)`` uint8 array in R, G, B order.

    Raises
    ------
    ValueError
        If ``rgb`` is not a uint8 ``(H, W, 3)`` array.
    """
    path = Path(path)
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8 or rgb.size == 0:
        raise ValueError(f"cannot save {path}: expected a non-empty (H, W, 3) uint8 RGB "
                         f"image, got shape {rgb.shape} dtype {rgb.dtype}")
    _write_png(path, np.ascontiguousarray(rgb[:, :, ::-1]))
