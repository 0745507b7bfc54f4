"""Where the simulation harnesses keep what they build once and reuse.

The Verilator models (:func:`ridgeflow.sim.harness.verilator_backend.build_model`), the
sensor's exported Verilog (:func:`ridgeflow.sim.harness.sensor_run.sensor_verilog_file`)
and the obstacle benchmark's rendered scenes are caches: keyed by what they are built
from, safe to delete, shared by parallel processes (each entry is built under a file
lock).  Each cache is a folder of its own, ``<root>/<name>`` (``verilator``,
``obstacle-bench``, ...), where ``<root>`` is the folder named by the environment
variable :data:`CACHE_ENV` (``RIDGEFLOW_CACHE_DIR``) when it is set, else ``build`` in
the working directory.  A function's own ``build_dir`` (a command's ``--cache``) wins
over both.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["CACHE_ENV", "cache_dir"]

#: The environment variable that moves every cache (default: ``build`` of the working
#: directory).
CACHE_ENV = "RIDGEFLOW_CACHE_DIR"


def cache_dir(name: str) -> Path:
    """The folder of the cache ``name``: ``$RIDGEFLOW_CACHE_DIR/<name>``, else
    ``build/<name>`` (relative to the working directory).  Not created here."""
    root = os.environ.get(CACHE_ENV, "")
    return (Path(root).expanduser() if root else Path("build")) / name
