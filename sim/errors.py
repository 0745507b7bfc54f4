"""The error a user's input causes, shared by the library and the command line.

Library functions that take paths, frames and options from a user raise
:class:`InputError` with a message that names the bad input; the command line
(:mod:`ridgeflow.sim.cli.main`) prints it as one line ``ridgeflow: error: ...``
and exits with status 2.  Everything else is a bug, and keeps its traceback.
"""

from __future__ import annotations

__all__ = ["InputError", "output_dir", "read_error"]


class InputError(ValueError):
    """Bad input from the user (a path, a frame, an option): printed as one line."""


def output_dir(path, what="output folder"):
    """``path`` as a :class:`pathlib.Path`, created with its parents; a folder that
    cannot be created (a file in the way, no permission, a read-only place) is an
    :class:`InputError` that names it."""
    from pathlib import Path
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the {what} {path}: {exc.strerror or exc}") from None
    return path


def read_error(path, exc: Exception, what="file") -> InputError:
    """The :class:`InputError` for a ``what`` at ``path`` that could not be read: the
    reason in words (no errno), e.g. ``cannot read ground truth x.flo: No such file or
    directory``."""
    reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    return InputError(f"cannot read {what} {path}: {reason}")
