"""The two simulators behind one call: Amaranth's simulator and Verilator.

Both backends stream frames through a stage top with the same timing model (see
:mod:`ridgeflow.sim.harness.pysim_backend`) and return the same ``(outputs, stats)``;
:func:`run_frames` picks one by name and, with ``vcd``, also writes the waveform,
a GTKWave save file and the JSON sidecar that :mod:`ridgeflow.sim.harness.vcd_compare`
reads back.
"""

from __future__ import annotations

__all__ = ["BACKENDS", "check_backend", "run_frames"]

#: The simulators, by the name the command line and the harnesses use.
BACKENDS = ("pysim", "verilator")


def check_backend(backend) -> str:
    """``backend`` if it names a simulator, else :class:`ValueError` (exact message)."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r} (known: {', '.join(BACKENDS)})")
    return backend


def run_frames(backend, top, frames, pattern, vblank=10, vcd=None, params=None, **kwargs):
    """Run stage top ``top`` on ``frames`` with ``backend``; returns ``(outputs, stats)``.

    ``kwargs`` go to that backend's ``run_frames`` (``progress``, ``timeout_factor``;
    ``name``, ``build_dir`` for Verilator).  With ``vcd`` (a path) the run also writes
    the waveform, ``<vcd>.gtkw`` and the sidecar ``<vcd>.json`` with ``params``.
    """
    check_backend(backend)
    if backend == "pysim":
        if vcd is not None:
            from ridgeflow.sim.harness.vcd_compare import run_pysim_vcd
            return run_pysim_vcd(top, frames, pattern, vcd, params, vblank, **kwargs)
        from ridgeflow.sim.harness.pysim_backend import run_frames as pysim_run
        return pysim_run(top, frames, pattern, vblank=vblank, **kwargs)
    from ridgeflow.sim.harness.verilator_backend import run_frames as verilator_run
    if vcd is not None:
        kwargs.update(vcd=vcd, vcd_params=params)
    return verilator_run(top, frames, pattern, vblank=vblank, **kwargs)
