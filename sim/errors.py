"""The error a user's input causes, shared by the library and the command line.

Library functions that take paths, frames and options from a user raise
:class:`InputError` with a message that names the bad input; the command line
(:mod:`ridgeflow.sim.cli.main`) prints it as one line ``ridgeflow: error: ...``
and exits with status 2.  Everything else is a bug, and keeps its traceback.
"""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad input from the user (a path, a frame, an option): printed as one line."""
