"""Stage tops: what is simulated and exported, one pixel stream in, one out.

======  =================================================  =====================
stage   contents                                           stream in -> out
======  =================================================  =====================
der     on-chip store of N - 1 frames -> Derivatives        8-bit pixels -> D
ofc     on-chip store of 2 derivative sets -> FlowPipeline  D -> flow
flow    der -> on-chip store of 2 derivative sets -> OFC    8-bit pixels -> flow
        (no derivative store with one set: ``lownoise``)
======  =================================================  =====================

Every top has ``i``, ``o``, run-time ``width``/``height`` (up to the
elaboration maxima) and ``error``.  N is the configuration's
``derivative_window`` (5 for ``paper``, 9 for ``lownoise``).  Output frame ``n``
belongs to input frame ``n``'s window: D of frame ``n - N // 2`` (der), flow of
frame ``n - 3`` (paper);
the first frames of a run, whose window is not yet full, are start-up frames
and carry no meaning (:func:`startup_frames`).
"""

from amaranth.hdl import Module, unsigned
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.golden.flow.config import FlowConfig, get_config

from ridgeflow.hdl.stream.chain import connect_chain
from ridgeflow.hdl.flow.derivatives import Derivatives, derivative_layout
from ridgeflow.hdl.memory.frame_store import OnChipFrameStore, stored_layout
from ridgeflow.hdl.stream.pixel import pixel_signature

__all__ = ["STAGES", "build_stage", "startup_frames", "output_centre_offset"]

STAGES = ("der", "ofc", "flow")


def startup_frames(stage, cfg) -> int:
    """Output frames at the start of a run whose window is not yet full."""
    nd = cfg.derivative_window - 1
    if stage == "der":
        return nd
    if stage == "ofc":
        return cfg.derivative_sets - 1
    return nd + cfg.derivative_sets - 1


def output_centre_offset(stage, cfg) -> int:
    """Output frame n describes input frame n - offset."""
    r = cfg.derivative_window // 2
    if stage == "der":
        return r
    if stage == "ofc":
        return (cfg.derivative_sets - 1) // 2
    return r + (cfg.derivative_sets - 1) // 2


class StageTop(wiring.Component):
    """A chain of stream blocks with shared run-time geometry."""

    def __init__(self, name, blocks, in_shape, out_shape, max_width, max_height):
        self.name = name
        self._blocks = blocks
        self.max_width, self.max_height = max_width, max_height
        super().__init__({
            "i": In(pixel_signature(in_shape)),
            "o": Out(pixel_signature(out_shape)),
            "width": In(range(max_width + 1)),
            "height": In(range(max_height + 1)),
            "error": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        error = connect_chain(m, self, self._blocks)
        if error is not None:
            m.d.comb += self.error.eq(error)
        return m


STORES = ("onchip", "external")


def build_stage(stage, config, max_width, max_height, store="onchip"):
    """The stage top ``stage`` of ``config`` (a FlowConfig or its name).

    ``store="onchip"`` puts the frame stores inside the top
    (:class:`OnChipFrameStore`); ``store="external"`` (stages ``der`` and
    ``ofc``) leaves them out: the top's input is then the store's lockstep
    stream (:func:`~ridgeflow.hdl.memory.frame_store.stored_layout`), which a memory outside
    the core, or the simulation's numpy model of one, provides.
    """
    if not isinstance(config, FlowConfig):
        config = get_config(config)
    if stage not in STAGES:
        raise ValueError(f"unknown stage {stage!r} (known: {', '.join(STAGES)})")
    if store not in STORES:
        raise ValueError(f"unknown frame store {store!r} (known: {', '.join(STORES)})")
    if store == "external" and stage == "flow":
        raise ValueError("the flow stage has its derivative store inside; "
                         "use store='external' with der or ofc")
    cfg, W, H = config, max_width, max_height
    onchip = store == "onchip"
    blocks = []
    if stage in ("der", "flow"):
        nd = cfg.derivative_window - 1
        if onchip:
            blocks.append(("frames", OnChipFrameStore(unsigned(8), nd, W, H)))
        blocks.append(("der", Derivatives(cfg, W, H)))
        in_shape = unsigned(8) if onchip else stored_layout(unsigned(8), nd)
    if stage in ("ofc", "flow"):
        from ridgeflow.hdl.flow.pipeline import FlowPipeline, flow_layout, input_layout
        if cfg.derivative_sets > 1 and (onchip or stage == "flow"):
            blocks.append(("dsets", OnChipFrameStore(derivative_layout(cfg),
                                                     cfg.derivative_sets - 1, W, H)))
        blocks.append(("ofc", FlowPipeline(cfg, W, H)))
        out_shape = flow_layout(cfg)
        if stage == "ofc":
            in_shape = derivative_layout(cfg) if onchip else input_layout(cfg)
    else:
        out_shape = derivative_layout(cfg)
    return StageTop(stage, blocks, in_shape, out_shape, W, H)
