"""One interface to every source of flow fields: golden models and hardware.

:func:`flow_fields` yields, for a sequence of frames, ``(index of the frame the
flow belongs to, flow in px/frame (H, W, 2) float32, valid (H, W) bool)``.
``model`` is ``float`` or ``fixed`` (the golden models) or ``hdl`` (the
simulated hardware, with ``backend`` ``pysim`` or ``verilator``).  With
``guard`` (a :class:`ridgeflow.sim.range_guard.RangeGuard`), each field's
``clamped`` flags are observed too.
"""

from __future__ import annotations

from ridgeflow.golden.flow.config import get_config
from ridgeflow.golden.flow.model import FlowModel

from ridgeflow.sim.errors import InputError
from ridgeflow.sim.harness.backends import BACKENDS
from ridgeflow.sim.toolchain.designs import hardware_stages, require_hardware

__all__ = ["MODEL_CHOICES", "BACKEND_CHOICES", "flow_fields", "config_or_error",
           "hdl_builds"]

MODEL_CHOICES = ("float", "fixed", "hdl")
BACKEND_CHOICES = BACKENDS


def config_or_error(name: str):
    try:
        return get_config(name)
    except ValueError as exc:
        raise InputError(str(exc)) from None


def hdl_builds(config) -> bool:
    """Whether ``hdl/`` builds the flow core (``--stage flow``, what ``--model hdl``
    runs) of ``config`` (:func:`ridgeflow.sim.toolchain.designs.hardware_stages`)."""
    return "flow" in hardware_stages(config)


def flow_fields(frames, config, model="fixed", backend="pysim", guard=None, **options):
    """An iterator of (centre index, flow px, valid) for each output of the sequence;
    ``guard`` (a :class:`~ridgeflow.sim.range_guard.RangeGuard`) observes each output's
    clamped pixels.  Bad input (too few frames, an unknown model or backend, a
    configuration without hardware for ``hdl``) raises :class:`InputError` at the call,
    before any work."""
    if len(frames) < config.frames_needed:
        raise InputError(f"configuration {config.name!r} needs at least "
                       f"{config.frames_needed} frames, got {len(frames)}")
    if model in ("float", "fixed"):
        return _golden_fields(FlowModel(config, model).run(frames), guard)
    if model != "hdl":
        raise InputError(f"unknown model {model!r} (known: {', '.join(MODEL_CHOICES)})")
    require_hardware(config, "flow")
    if backend not in BACKEND_CHOICES:
        raise InputError(f"unknown backend {backend!r} "
                       f"(known: {', '.join(BACKEND_CHOICES)})")
    from ridgeflow.sim.harness.hdl_flow import flow_fields as hdl_flow_fields
    return hdl_flow_fields(frames, config, backend, guard=guard, **options)


def _golden_fields(outputs, guard):
    for centre, st in outputs:
        if guard is not None:
            guard.observe(st.clamped)
        yield centre, st.flow_px, st.valid
