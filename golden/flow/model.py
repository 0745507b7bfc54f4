"""The golden flow models: whole-frame runs with every intermediate stage kept.

``FlowModel(config, model="fixed")`` is the bit-exact integer model, the
contract the hardware meets; ``model="float"`` is the float reference with the
same masks and ranges but no rounding.  Both produce :class:`FlowStages`.

Sequences
---------
A configuration needs ``frames_needed`` consecutive frames (paper: 7, F0..F6)
per output; the output belongs to the centre frame.  :meth:`FlowModel.run`
streams a sequence and caches derivative sets, as the hardware does: each new
frame costs one derivative set and one flow field.  The first and last
``frames_needed // 2`` frames of a sequence get no flow (start-up and end).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ridgeflow.golden.flow.arith import IntegerArithmetic, RealArithmetic
from ridgeflow.golden.flow.config import FlowConfig, get_config
from ridgeflow.golden.flow.ridge import ridge_flow_fixed, ridge_flow_float
from ridgeflow.golden.flow.stages import (derivative_set, spatial_smooth, temporal_smooth,
                     tensor_products, tensor_smooth, velocity_smooth)

__all__ = ["FlowModel", "FlowStages", "MODELS"]

MODELS = ("fixed", "float")


@dataclass
class FlowStages:
    """Every stage's output for one flow field (arrays (H, W[, C]))."""

    config: FlowConfig
    model: str
    derivatives: list            # derivative sets read, oldest first: (H, W, 3)
    temporal: np.ndarray         # (H, W, 3)
    spatial_x: np.ndarray        # (H, W, 3)
    spatial: np.ndarray          # (H, W, 3)
    products: np.ndarray         # (H, W, 6)
    tensor_x: np.ndarray         # (H, W, 6)
    tensor: np.ndarray           # (H, W, 6)
    ridge: dict                  # det_tensor, gate, rss, k, det, raw, valid, clamped, confidence
    flow: np.ndarray             # (H, W, 2): integer units 2^-output_frac_bits, or px
    valid: np.ndarray            # (H, W) bool
    saturation: dict = field(default_factory=dict)

    @property
    def clamped(self) -> np.ndarray:
        """(H, W) bool: the pixel's raw flow was limited by the clamp to
        [flow_min, flow_max] (:func:`ridgeflow.golden.flow.ridge.clamp_hit`; every
        pixel of the frame, border included).  The flow core's output carries it
        with the centre tap of velocity smoothing, so it is the same array at the
        output."""
        return self.ridge["clamped"]

    @property
    def clamped_count(self) -> int:
        """Pixels of the field whose raw flow was clamped: the sensor's
        ``flow_clamped`` register for this frame."""
        return int(np.count_nonzero(self.ridge["clamped"]))

    @property
    def clamped_share(self) -> float:
        """:attr:`clamped_count` over the field's pixels (0..1)."""
        return self.clamped_count / self.ridge["clamped"].size

    @property
    def confidence(self) -> np.ndarray:
        """(H, W) int64, 0..15: the ridge stage's confidence code
        (:func:`ridgeflow.golden.flow.ridge.confidence_code`, a log2 scale of the
        smallest eigenvalue of the regularised tensor) carried with the centre tap
        of velocity smoothing, so at the output's pixels; 0 where the output is not
        :attr:`valid` (border and ``det <= 0``), at least 1 where it is."""
        return np.where(self.valid, self.ridge["confidence"], 0)

    @property
    def raw(self) -> np.ndarray:
        return self.ridge["raw"]

    @property
    def flow_px(self) -> np.ndarray:
        """The smoothed flow in pixels per frame (float32)."""
        if self.model == "fixed":
            return (self.flow / float(1 << self.config.output_frac_bits)).astype(np.float32)
        return self.flow.astype(np.float32)

    @property
    def raw_px(self) -> np.ndarray:
        if self.model == "fixed":
            return (self.raw / float(1 << self.config.flow_frac_bits)).astype(np.float32)
        return self.raw.astype(np.float32)


def interior_mask(shape, border: int) -> np.ndarray:
    """True at least ``border`` pixels from every edge."""
    H, W = shape
    m = np.zeros((H, W), bool)
    if H > 2 * border and W > 2 * border:
        m[border:H - border, border:W - border] = True
    return m


class FlowModel:
    """Golden flow model of one configuration.

    Parameters
    ----------
    config : FlowConfig or str
        The configuration (or its name).
    model : {"fixed", "float"}
        Bit-exact integer model, or the float reference.
    saturate : bool
        Float model only: keep the integer model's range limits.
    byte_derivatives : bool
        Float model only: keep the derivative sets' format, three signed bytes
        (values rounded to integers); False gives unrounded derivatives.
    """

    def __init__(self, config: FlowConfig | str = "paper", model: str = "fixed",
                 saturate: bool = True, byte_derivatives: bool = True):
        if isinstance(config, str):
            config = get_config(config)
        if model not in MODELS:
            raise ValueError(f"unknown model {model!r} (known: {', '.join(MODELS)})")
        self.config = config
        self.model = model
        self.saturate = saturate
        self.byte_derivatives = byte_derivatives

    def _arith(self):
        if self.model == "fixed":
            return IntegerArithmetic(self.config)
        return RealArithmetic(self.config, saturate=self.saturate,
                              byte_derivatives=self.byte_derivatives)

    # -- single stages ---------------------------------------------------
    def derivatives(self, frames) -> np.ndarray:
        """D of the centre of ``derivative_window`` frames (oldest first)."""
        frames = [self._check_frame(f) for f in frames]
        return derivative_set(frames, self.config, self._arith())

    def derivative_sets(self, frames) -> dict[int, np.ndarray]:
        """``{frame index: D}`` for every frame of ``frames`` with a whole derivative
        window (``derivative_window // 2`` frames on each side)."""
        r = self.config.derivative_window // 2
        return {j: self.derivatives(frames[j - r:j + r + 1]) for j in range(r, len(frames) - r)}

    def flow_from_derivatives(self, dsets) -> FlowStages:
        """Pipeline 2 on ``derivative_sets`` derivative sets (oldest first)."""
        cfg, ar = self.config, self._arith()
        g = temporal_smooth(dsets, cfg, ar)
        sx, s = spatial_smooth(g, cfg, ar)
        p = tensor_products(s, cfg, ar)
        tx, t = tensor_smooth(p, cfg, ar)
        if self.model == "fixed":
            ridge = ridge_flow_fixed(t, cfg)
        else:
            ridge = ridge_flow_float(t, cfg, saturate=self.saturate)
        flow = velocity_smooth(ridge["raw"], cfg, ar)
        valid = ridge["valid"] & interior_mask(flow.shape[:2], cfg.border)
        return FlowStages(cfg, self.model, list(dsets), g, sx, s, p, tx, t, ridge,
                          flow, valid, dict(ar.report.clipped))

    def flow(self, frames) -> FlowStages:
        """One flow field from exactly ``frames_needed`` frames (oldest first)."""
        cfg = self.config
        if len(frames) != cfg.frames_needed:
            raise ValueError(f"configuration {cfg.name!r} needs {cfg.frames_needed} "
                             f"frames per flow field, got {len(frames)}")
        return next(iter(self.run(frames)))[1]

    # -- sequences -----------------------------------------------------------
    def run(self, frames):
        """Yield ``(index of the centre frame, FlowStages)`` along a sequence.

        ``frames`` is any iterable of (H, W) uint8 arrays of one size.
        """
        cfg = self.config
        nd = cfg.derivative_window
        window: deque = deque(maxlen=nd)
        dsets: deque = deque(maxlen=cfg.derivative_sets)
        dclips: deque = deque(maxlen=cfg.derivative_sets)
        shape = None
        for i, f in enumerate(frames):
            f = self._check_frame(f)
            if shape is None:
                shape = f.shape
            elif f.shape != shape:
                raise ValueError(f"frame {i} is {f.shape[1]}x{f.shape[0]}, "
                                 f"expected {shape[1]}x{shape[0]}")
            window.append(f)
            if len(window) < nd:
                continue
            dar = self._arith()
            dsets.append(derivative_set(list(window), cfg, dar))
            dclips.append(dar.report.clipped["derivative"])
            if len(dsets) < cfg.derivative_sets:
                continue
            # The newest set is centred nd//2 frames back; the output sits at
            # the centre of the temporal support.
            centre = i - nd // 2 - (cfg.derivative_sets - 1) // 2
            stages = self.flow_from_derivatives(list(dsets))
            stages.saturation["derivative"] = sum(dclips)
            yield centre, stages

    @staticmethod
    def _check_frame(f) -> np.ndarray:
        f = np.asarray(f)
        if f.ndim != 2:
            raise ValueError(f"frames must be 2-D grey images, got shape {f.shape}")
        if f.dtype != np.uint8:
            raise ValueError(f"frames must be uint8, got {f.dtype}")
        return f
