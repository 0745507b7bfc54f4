"""One interface to every source of flow fields: golden models and hardware.

:func:`flow_fields` yields, for a sequence of frames, ``(index of the frame the
flow belongs to, flow in px/frame (H, W, 2) float32, valid (H, W) bool)``.
``model`` is ``float`` or ``fixed`` (the golden models) or ``hdl`` (the
simulated hardware, with ``backend`` ``pysim`` or ``verilator``).
"""

from __future__ import annotations

from golden.config import get_config
from golden.model import FlowModel

from .cli import CLIError

__all__ = ["MODEL_CHOICES", "BACKEND_CHOICES", "flow_fields", "config_or_error"]

MODEL_CHOICES = ("float", "fixed", "hdl")
BACKEND_CHOICES = ("pysim", "verilator")



def config_or_error(name: str):
    try:
        return get_config(name)
    except ValueError as exc:
        raise CLIError(str(exc)) from None


def flow_fields(frames, config, model="fixed", backend="pysim", **options):
    """Yield (centre index, flow px, valid) for each output of the sequence."""
    if len(frames) < config.frames_needed:
        raise CLIError(f"configuration {config.name!r} needs at least "
                       f"{config.frames_needed} frames, got {len(frames)}")
    if model in ("float", "fixed"):
        for centre, st in FlowModel(config, model).run(frames):
            yield centre, st.flow_px, st.valid
        return
    if model != "hdl":
        raise CLIError(f"unknown model {model!r} (known: {', '.join(MODEL_CHOICES)})")
    if backend not in BACKEND_CHOICES:
        raise CLIError(f"unknown backend {backend!r} "
                       f"(known: {', '.join(BACKEND_CHOICES)})")
    from .hdl_flow import flow_fields as hdl_flow_fields
    yield from hdl_flow_fields(frames, config, backend, **options)


def add_model_arguments(parser, hdl=True):
    """The --model/--config/--backend options shared by eval, flow and obstacles."""
    parser.add_argument("--model", default="fixed", choices=MODEL_CHOICES if hdl
                        else MODEL_CHOICES[:2],
                        help="flow source: float or fixed golden model, or the "
                             "simulated hardware (default: fixed)")
    parser.add_argument("--config", default="paper",
                        help="algorithm configuration (default: paper)")
    if hdl:
        parser.add_argument("--backend", default="pysim", choices=BACKEND_CHOICES,
                            help="simulator for --model hdl (default: pysim)")
