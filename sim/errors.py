"""The error a user's input causes, shared by the library and the command line.

Library functions that take paths, frames and options from a user raise
:class:`InputError` with a message that names the bad input; the command line
(:mod:`ridgeflow.sim.cli.main`) prints it as one line ``ridgeflow: error: ...``
and exits with status 2.  Everything else is a bug, and keeps its traceback.
"""

from __future__ import annotations

__all__ = ["InputError", "output_dir", "output_file", "check_not_input", "read_error"]


class InputError(ValueError):
    """Bad input from the user (a path, a frame, an option): printed as one line."""


def _real(path):
    """``path`` absolute, with symbolic links and ``..`` resolved (as far as it exists)."""
    import os
    from pathlib import Path
    return Path(os.path.realpath(os.path.abspath(os.fspath(path))))


def _existing_inputs(inputs):
    """``(given, resolved)`` of each input that exists (a missing one cannot be written
    over; the command reports it as missing)."""
    from pathlib import Path
    found = []
    for given in inputs:
        if given is None:
            continue
        given = Path(given)
        if given.exists():
            found.append((given, _real(given)))
    return found


def check_not_input(path, inputs=(), what="output folder", folder=True):
    """Refuse an output that would write over or into an input, before any work.

    Parameters
    ----------
    path : str or os.PathLike
        The output: a folder (``folder=True``) that the command writes into, or one
        file (``folder=False``).
    inputs : iterable of str, os.PathLike or None
        The command's inputs (frame folders, videos, camera files, ground truth);
        ``None`` entries and paths that do not exist are skipped.
    what : str
        The output's name in the message (``"output folder"``, ``"waveform"``).
    folder : bool
        Whether ``path`` is a folder.

    Raises
    ------
    InputError
        An output folder that is an input, lies inside an input (a folder; or a file,
        a path that cannot be made), or contains an input (a folder or a file); an
        output file that is an input or lies inside one.  Paths are compared after
        resolving symbolic links.  E.g. ``the output folder a/frames is the input
        folder a/frames: write the outputs elsewhere (no command writes over or into
        its inputs)``.
    """
    out = _real(path)
    for given, real in _existing_inputs(inputs):
        kind = "input folder" if real.is_dir() else "input file"
        if out == real:
            problem = f"is the {kind} {given}"
        elif real in out.parents:
            problem = f"is inside the {kind} {given}"
        elif folder and out in real.parents:
            problem = f"contains the {kind} {given}"
        else:
            continue
        raise InputError(f"the {what} {path} {problem}: write the outputs elsewhere "
                         f"(no command writes over or into its inputs)")


def output_dir(path, what="output folder", inputs=()):
    """``path`` as a :class:`pathlib.Path`, created with its parents.

    A folder that is, contains or lies inside one of ``inputs`` (see
    :func:`check_not_input`), or that cannot be created (a file in the way, no
    permission, a read-only place), is an :class:`InputError` that names it.
    """
    from pathlib import Path
    path = Path(path)
    check_not_input(path, inputs, what)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the {what} {path}: {exc.strerror or exc}") from None
    return path


def output_file(path, what="output file", inputs=()):
    """``path`` (one file to be written) as a :class:`pathlib.Path`, its folder created.

    A file that is one of ``inputs`` or lies inside an input folder (see
    :func:`check_not_input`), or whose folder cannot be created, is an
    :class:`InputError`.
    """
    from pathlib import Path
    path = Path(path)
    check_not_input(path, inputs, what, folder=False)
    if path.is_dir():
        raise InputError(f"the {what} {path} is a folder, not a file name")
    output_dir(path.resolve().parent, f"{what} folder")
    return path


def read_error(path, exc: Exception, what="file") -> InputError:
    """The :class:`InputError` for a ``what`` at ``path`` that could not be read: the
    reason in words (no errno), e.g. ``cannot read ground truth x.flo: No such file or
    directory``."""
    reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    return InputError(f"cannot read {what} {path}: {reason}")
