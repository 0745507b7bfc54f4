"""Obstacle detection from the vertical flow (spec, section 4): golden models.

:class:`FloatObstacleModel` is the reference in px/frame floats;
:class:`IntegerObstacleModel` is the bit-exact integer contract for the
Amaranth pipeline (input: the flow core's ``v`` in s4.8, i.e. value/256 px,
and its valid flag).  Both have the same structure, row by row and causal, as
the hardware streams it at one pixel per clock.  ``speed`` and ``yaw`` are not
inputs: they are estimated.  Only ``v`` is used.

Geometry (elaboration constants)
--------------------------------
Pixel ``(row j, column i)``: ``x = i - cx``, ``y = j - cy``,
``s_j = y cos(theta) + f sin(theta)``.  For the floor (spec, section 4)::

    v(x, y) = (V / (f h)) s^2  -  (w / f) s x  =  g_j + beta_j x

so row ``j`` is a line in ``x`` with offset ``g_j`` (translation) and slope
``beta_j = rho s_j``, ``rho = -w/f`` the same for every row.  An obstacle point
is nearer than the floor seen at the same pixel: its residual is positive
(exactly ``g_j (Z_floor / Z_obstacle - 1)``).

Pipeline, per frame (``j`` = row, rows arrive top to bottom)
----------------------------------------------------------
Rows with floor (``s_j > 4`` px) and rows without (at and above the
horizon) go through the same steps; in a row without floor every residual
is mirrored (``e' = -e``, ``r' = -r``): a static point seen above the
horizon is higher than the camera and rises in the image as the vehicle
drives forward, so obstacles are positive in ``e'`` and ``r'`` in every row.
``N_j`` is the noise measured for row ``j`` (step 3), in px/frame.

0. **Pre-filter**: ``v`` (saturated to s12) is smoothed by the separable mask
   ``prefilter_taps`` (the flow core's own velocity mask ``[1 1 1 2 1 1 1] /
   8`` along ``x`` then ``y``, edges replicated; integer: exact sums, one
   rounding half up by 6 bits, saturated to s12;
   :mod:`ridgeflow.golden.obstacle.prefilter`); ``valid`` is unchanged.  Every
   step below works on the smoothed ``v``: the flow core's errors are
   correlated over about its window, and a second pass of it lowers the floor's
   false positives (docs/obstacles.md).

1. **Prior of row j** from row ``j-2`` of this frame (see *Causality*):
   offset ``P_j = off_{j-2} (s_j / s_{j-2})^2`` (0 when row ``j-2`` or row
   ``j`` has no floor), slope ``Bp_j = rho_{j-2} s_j``.
   ``Dp_j = max(P_j, 0) + sigma``.
2. **Gated least-squares fit of row j** while it streams in: a valid pixel is
   an inlier when ``-max(0.5 Dp_j, 2 N_{j-2}) <= e' <= (5/16) Dp_j`` with
   ``e = v - P_j - Bp_j x``: the gate is tight on the side obstacles are on
   and at least two noise levels wide on the other (``N_{j-2}`` is the
   seed 0.125 px/frame for the first two rows of a frame and of each side of
   the horizon).  Accumulators (inliers, and all valid pixels):
   ``n, Sx, Sxx, Sv, Sxv``.  Row slope ``b_j = (n Sxv - Sx Sv) / (n Sxx - Sx^2)``.
3. **Confidence and noise**: ``c_j = n_inliers / W``; the row is *trusted*
   when ``n_inliers >= W/4``.  The noise is measured on the detector's own
   final residual ``r'`` (step 6): each fitted row, as it leaves, gives its
   **residual noise sums** ``sum max(-r', 0)`` and the count over its valid
   pixels (the side obstacles cannot be on: twice the mean is the mean
   absolute deviation of a symmetric noise, 0 on exact flow).  ``N_j`` is a
   running average (decay 3/4 per row) of twice their mean over the rows
   ``<= j - 2`` of row ``j``'s side of the horizon (row ``j - 1`` is still
   leaving when row ``j``'s results are computed), the seed while there are
   none.  This is what the hardware measures on the frame it processes;
   nothing about the scene is assumed.
4. **Slope combination** (ground-plane model ``beta_j / s_j = -w/f``, for
   the points at infinity above the horizon as well), a running weighted
   least-squares estimate of ``rho`` over the rows seen::

       num_j = 7/8 num_{j-1} + c_j b_j s_j,   den_j = 7/8 den_{j-1} + c_j s_j^2
       rho_j = num_j / den_j,                 beta_j = rho_j s_j

   seeded at the frame start with the previous frame's global ``rho`` (weight
   of one row of ``W/4`` pixels at ``s = f/2``).  De-rotation subtracts
   ``beta_j x``.  The decay (``slope_decay``, 7/8: about eight rows) and the
   gate's noise levels (``gate_noise``, 2) are parameters of
   :class:`ObstacleParams`, chosen on the tuning seeds.
5. **De-translation: robust per-row offset** ``off_j = (Sv - beta_j Sx) / n``
   over the inliers of a floor row (0 above the horizon: points at
   infinity).  An untrusted floor row with ``>= W/4`` valid pixels
   re-acquires (the same formula over all valid pixels, confidence 0: used
   for nothing but the offset), otherwise ``off_j = P_j``.  Then a floor row's
   offset is **capped** at 7/4 of the last frame's ground model, ``off_j <= 1.75
   K s_j^2`` (step 9; while ``K > 0`` is known): a box that covers most of a row
   takes its fit (its pixels become the inliers, and the chain of priors
   carries it down), and the row's offset is then the box's flow, not the
   floor's (``offset_cap``).
6. **Normalisation and threshold**: ``r = v - off_j - beta_j x``; floor
   rows: ``D_j = max(off_j, 0) / 2 + sigma + 5 N_j``, candidate when
   ``r / D_j > 0.5`` (hardware: ``2 r > D_j``, no division); rows without
   floor: ``D_j = sigma + 5 N_j``, candidate when ``r' / D_j > 0.5``.
   ``sigma = 2/256`` px/frame (the quantisation of ``v``).  So a candidate
   always needs a residual of 2.5 measured noise levels, plus a quarter of
   the floor's own parallax below the horizon (the flow core's window
   spreads an obstacle's flow into the floor around it, so its residual is
   about half the exact one).
7. **Rows that cannot detect**: a floor row has no candidates when its
   expected parallax is below the measured noise, ``off_j <= N_j``, or when
   the flow core does not follow the floor there: ``off_j < 0.8 K s_j^2``
   with ``K`` the last frame's ground-plane estimate (step 9; the flow core
   underestimates large flows, by half at the bottom of scenes with 4
   px/frame there, where its errors reach 1 px/frame).
8. **Smoothing**: a spatial majority over 17 rows x 33 columns (``>= 340``
   of 561 candidates, zero outside the frame), then a 1-of-3 temporal vote
   over the last three majority frames (a pixel stays marked for two frames
   after its majority: the majority alone keeps the floor clean, and the flow
   core's estimate on an obstacle varies from frame to frame); the result is
   ANDed with ``valid``.
9. **Frame estimates**: ``rho`` from the trusted floor rows with
   ``off_j <= 1 px/frame`` (``sum c_j b_j s_j / sum c_j s_j^2``), yaw
   ``w = -f rho``; ``K = sum c_j off_j s_j^2 / sum c_j s_j^4`` over the same
   rows, speed ``V = K f h``.

:meth:`ObstacleParams.old_design` is the constant-threshold detector in the same
parameters: ``sigma = 15/256`` px/frame and no noise (``D_j = max(off_j, 0)
+ sigma``), no row rules, no pre-filter, a 5 x 5 majority of 21 with a 2-of-3
vote, and rows without floor not fitted but de-rotated with the previous
frame's ``rho`` (``|r| > 0.5 sigma``, nothing on a sequence's first frame,
whose rows without floor the temporal vote then does not count).

Causality
---------
Row ``j``'s gate uses only rows ``<= j-2`` of this frame; its output uses rows
``<= j`` of this frame and the previous frame's ``rho`` (the slope seed) and
``K`` (the consistency rule); rows of the pre-filtered ``v``, so of the input
rows ``<= j + 3`` (the pre-filter's window; in hardware it delays the rows by
3).  In hardware: row
``j`` streams into line buffer 1 and the gated accumulators (period ``j``);
its divisions (``b_j``, ``rho_j``, ``off_j``, sequential, one row time) run in
period ``j+1`` while row ``j+1`` streams in; so when row ``j`` streams in, row
``j-1``'s results are not ready yet, and its gate takes row ``j-2``'s; in
period ``j+2`` row ``j`` leaves the 2-row line buffer with ``r`` and ``D_j``.

Parameters
----------
Every constant above is a field of :class:`ObstacleParams` (the defaults are the
design); :meth:`IntegerObstacleModel.widths` gives the integer model's word widths.
The measurements behind the choices are in docs/obstacles.md and the research log
docs/research/2026-12-obstacle-tuning.md.

Hardware state (integer model, 320x240)
---------------------------------------
Line buffers: the pre-filter's ``y`` pass (the first of its two), 6 rows of
(v s12, valid) = 13 bits x W; 2 rows of (V s12, valid) = 13 bits x W (a row waits two row
times for its fit); 16 rows of 4 bits (candidate, valid, row_ok, floor) for the
17x33 majority.
Per-row accumulators, gated and all-valid (:meth:`IntegerObstacleModel.widths`):
``n`` u9, ``SX`` s18, ``SXX`` s26, ``SV`` s21, ``SXV`` s29; per-row
sequential divisions (up to W cycles each): ``b_j`` (51-bit dividend, 35-bit
divisor, 20-bit quotient), ``rho_j`` (num s42 / den s35), ``off_j``.  Per-row
state: ``off_{j-1}, off_{j-2}`` (s13), ``rho_{j-1}, rho_{j-2}`` (s24),
``num``, ``den``; the residual noise sums of rows ``j-1`` and ``j-2`` (u25 and
u9 each, from the threshold stage) and their running sums.  Per frame: yaw sums (s48 / s41), speed sums (s49 / s56),
two divisions at the frame end, ``rho_prev`` (s24).  Per pixel: two
``B x X`` products (20 x 11 bits, or adders stepping by ``2B``; the rotation
term is s16, the residual s16), compares against small multiples of ``Dp``
and ``D``.  Temporal memory: the last two
majority frames, 2 x H x W bits (153.6 kbit), and one "had a yaw" bit per
stored frame.  Constant ROMs (elaboration, from the camera): ``S_j``, ``Q_j``
(H entries each).
"""

from __future__ import annotations

import json
import math
import os
from collections import deque
from dataclasses import dataclass, field
from typing import Iterable, Iterator

import numpy as np

from ridgeflow.golden.fixedpoint import round_shift, saturate, signed_bits_for
from ridgeflow.golden.obstacle.prefilter import prefilter_float, prefilter_shift, prefilter_v

__all__ = [
    "Camera", "ObstacleParams", "ObstacleFrame", "FloatObstacleModel",
    "IntegerObstacleModel", "obstacle_model", "round_div", "majority",
    "temporal_vote", "OBSTACLE_MODELS", "V_FRAC_BITS", "quantise_flow",
]

#: Fraction bits of the flow core's output, the integer model's input (s4.8).
V_FRAC_BITS = 8
OBSTACLE_MODELS = ("float", "fixed")


# --------------------------------------------------------------------------
# Camera and parameters
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Camera:
    """The camera parameters the detector is elaborated with.

    ``focal_px`` (pixels), ``cx, cy`` (principal point, pixel-centre
    coordinates), ``height_m`` (above the floor), ``pitch_deg`` (down).
    """

    focal_px: float
    cx: float
    cy: float
    height_m: float
    pitch_deg: float

    def __post_init__(self):
        for name in ("focal_px", "cx", "cy", "height_m", "pitch_deg"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"camera {name} must be a finite number, not {v!r}")
            object.__setattr__(self, name, float(v))
        if self.focal_px <= 0:
            raise ValueError(f"camera focal_px must be positive, not {self.focal_px}")
        if self.height_m <= 0:
            raise ValueError(f"camera height_m must be positive, not {self.height_m}")
        if not -90 < self.pitch_deg < 90:
            raise ValueError(f"camera pitch_deg must be in (-90, 90), not {self.pitch_deg}")

    @classmethod
    def from_dict(cls, d: dict) -> "Camera":
        """From a ``camera.json`` dict (extra keys are ignored)."""
        missing = [k for k in ("focal_px", "cx", "cy", "height_m", "pitch_deg") if k not in d]
        if missing:
            raise ValueError(f"camera parameters lack {', '.join(missing)}")
        return cls(d["focal_px"], d["cx"], d["cy"], d["height_m"], d["pitch_deg"])

    @classmethod
    def from_json(cls, path: str | os.PathLike) -> "Camera":
        with open(path) as f:
            try:
                d = json.load(f)
            except json.JSONDecodeError as exc:
                raise ValueError(f"{path}: not valid JSON ({exc})") from None
        if not isinstance(d, dict):
            raise ValueError(f"{path}: expected a JSON object")
        return cls.from_dict(d)

    @property
    def theta(self) -> float:
        return math.radians(self.pitch_deg)

    def s_rows(self, height: int) -> np.ndarray:
        """``s(y_j) = y cos(theta) + f sin(theta)`` for rows ``0..height-1`` (float64)."""
        y = np.arange(height) - self.cy
        return y * math.cos(self.theta) + self.focal_px * math.sin(self.theta)

    def ground_flow(self, width: int, height: int, speed: float, yaw: float) -> tuple:
        """(g, rot): the floor's translational ``v`` per row (0 where ``s <= 0``)
        and rotational ``v`` per pixel, px/frame, for a speed (m/frame) and yaw
        (rad/frame, positive = right)."""
        s = self.s_rows(height)[:, None]
        x = (np.arange(width) - self.cx)[None, :]
        g = np.where(s > 0, speed / (self.focal_px * self.height_m) * s * s, 0.0)
        return np.broadcast_to(g, (height, width)), -(yaw / self.focal_px) * s * x


@dataclass(frozen=True)
class ObstacleParams:
    """The detector's design constants (the module docstring says what each does).

    The defaults are the design; :meth:`old_design` gives the constant-threshold
    detector (a fixed normaliser floor, rows without floor de-rotated with the
    previous frame's yaw), which these parameters also express.
    """

    sigma_px: float = 2 / 256       # floor of the normaliser (quantisation), px/frame
    threshold: float = 0.5          # on the normalised residual (fixed by the spec)
    s_min_px: float = 4.0           # rows with s <= s_min have no floor
    gate_below: float = 0.5         # inlier gate, x Dp, below the prediction
    gate_above: float = 5 / 16      # ... and above it
    min_inliers: float = 0.25       # trusted: inliers >= min_inliers * W
    slope_decay: float = 0.875      # running slope average, per row (1/2, 3/4 or 7/8)
    trust_max_offset_px: float = 1.0  # rows used for the yaw / speed estimates
    no_floor_rows: str = "motion"   # rows without floor: "motion" is obstacle, or "never"
    spatial_size: int = 17          # spatial majority window: rows (odd)
    spatial_width: int = 33         # ... and columns (odd)
    spatial_min: int = 340          # ... candidates needed in it
    temporal_frames: int = 3        # temporal vote over the last N frames
    temporal_min: int = 1           # ... k of them
    noise_scale: float = 5.0        # D = parallax_scale max(off, 0) + sigma + noise_scale N_j
    parallax_scale: float = 0.5     # ... 1, 1/2 or 1/4 (a shift in hardware)
    sky_noise_scale: float = 5.0    # rows without floor: 2 r' > sigma + this * N_j
    gate_noise: float = 2.0         # the gate reaches at least gate_noise * N_{j-2} below
    parallax_min: float = 1.0       # floor rows have candidates only if off_j > this * N_j
    consistency: float = 0.8        # ... and off_j >= this * the last frame's K s_j^2
    offset_cap: float = 1.75        # floor rows: off_j <= this * the last frame's K s_j^2 (0: none)
    noise_decay: float = 0.75       # running noise over the rows (0: row j-2's alone)
    noise_seed_px: float = 0.125    # N before a frame's first rows (and after the horizon)
    sky_fit: bool = True            # rows without floor fitted (slopes join the running rho)
    prefilter_taps: tuple = (1, 1, 1, 2, 1, 1, 1)  # separable smoothing of v first ((1,): none)

    def __post_init__(self):
        for name in ("spatial_size", "spatial_width"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1 or v % 2 != 1:
                raise ValueError(f"{name} must be a positive odd integer, not {v!r}")
        if not 0 <= self.spatial_min <= self.spatial_size * self.spatial_width:
            raise ValueError("spatial_min must be in 0..spatial_size*spatial_width")
        if self.parallax_scale not in (1, 0.5, 0.25):
            raise ValueError(f"parallax_scale must be 1, 1/2 or 1/4, not {self.parallax_scale!r}")
        if self.no_floor_rows not in ("motion", "never"):
            raise ValueError("no_floor_rows must be 'motion' or 'never'")
        if not 1 <= self.temporal_min <= self.temporal_frames:
            raise ValueError("need 1 <= temporal_min <= temporal_frames")
        for name in ("noise_scale", "sky_noise_scale", "gate_noise", "parallax_min",
                     "consistency", "offset_cap", "noise_seed_px", "sigma_px"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v < 64:
                raise ValueError(f"{name} must be a number in [0, 64), not {v!r}")
        if self.noise_decay not in (0, 0.5, 0.75, 0.875):
            raise ValueError(f"noise_decay must be 0, 1/2, 3/4 or 7/8, not {self.noise_decay!r}")
        if not isinstance(self.prefilter_taps, tuple):
            raise ValueError(f"prefilter_taps must be a tuple, not {self.prefilter_taps!r}")
        prefilter_shift(self.prefilter_taps)

    @classmethod
    def old_design(cls, **changes) -> "ObstacleParams":
        """The constant-threshold detector: ``sigma = 15/256`` px/frame, no measured noise,
        rows without floor de-rotated with the previous frame's yaw, ``|2 r| > SIG``."""
        base = dict(sigma_px=15 / 256, noise_scale=0.0, sky_noise_scale=0.0, gate_noise=0.0,
                    parallax_min=0.0, consistency=0.0, offset_cap=0.0, sky_fit=False,
                    parallax_scale=1.0, prefilter_taps=(1,), slope_decay=0.75,
                    spatial_size=5, spatial_width=5, spatial_min=21, temporal_min=2)
        return cls(**{**base, **changes})


@dataclass
class ObstacleFrame:
    """One frame's result.

    ``mask`` (H, W) bool, the detection; ``candidates`` before smoothing;
    ``majority`` after the spatial majority; ``yaw_rad_per_frame`` and
    ``speed_m_per_frame`` estimated (None until a frame had trusted rows);
    ``rows``: per-row intermediate values (arrays of length H; integers in
    the units of :class:`IntegerObstacleModel` for the integer model, px/frame
    floats for the float model); ``residual``: (H, W) ``r``.
    """

    mask: np.ndarray
    candidates: np.ndarray
    majority: np.ndarray
    residual: np.ndarray
    yaw_rad_per_frame: float | None
    speed_m_per_frame: float | None
    rows: dict = field(default_factory=dict)
    raw: dict = field(default_factory=dict)

    def candidates_at(self, ratio: float, valid) -> np.ndarray:
        """The candidates a threshold at another ``ratio`` of the normalised residual
        would give, before any smoothing: ``valid`` pixels of the rows that may detect
        (``rows["enabled"]``) with ``residual > ratio * rows["norm"]`` (the residual
        and ``D`` of the model's units, mirrored in rows without floor).  At the
        design's 0.5 these are ``candidates`` exactly (with ``sky_fit``, the design's
        setting; :meth:`ObstacleParams.old_design` thresholds its rows without
        floor otherwise).  A diagnostic of what the flow gives the threshold: it
        changes nothing in the detector."""
        if isinstance(ratio, bool) or not isinstance(ratio, (int, float)) or not ratio > 0:
            raise ValueError(f"ratio must be a positive number, not {ratio!r}")
        valid = np.asarray(valid, dtype=bool)
        if valid.shape != self.residual.shape:
            raise ValueError(f"valid is {valid.shape}, the frame {self.residual.shape}")
        enabled = np.asarray(self.rows["enabled"], bool)[:, None]
        norm = np.asarray(self.rows["norm"])[:, None]
        return valid & enabled & (self.residual > ratio * norm)


# --------------------------------------------------------------------------
# Shared integer helpers (also the hardware's contract)
# --------------------------------------------------------------------------

def round_div(n: int, d: int) -> int:
    """``n / d`` for ``d > 0``, magnitude rounded half up, then the sign.

    ``sign(n) * floor((2|n| + d) / (2d))``: what a sequential restoring
    divider on magnitudes followed by a rounding step produces.
    """
    if d <= 0:
        raise ValueError("round_div needs a positive divisor")
    q = (2 * abs(n) + d) // (2 * d)
    return -q if n < 0 else q


def majority(bits: np.ndarray, size: int, need: int, width: int | None = None) -> np.ndarray:
    """Spatial majority: True where ``>= need`` of the ``size`` rows x ``width``
    columns neighbourhood (``width`` defaults to ``size``; zero outside the
    image) are True."""
    if need <= 0:
        return np.ones(bits.shape, bool)
    width = size if width is None else width
    ry, rx = size // 2, width // 2
    h, w = bits.shape
    # a box sum by running sums along each axis (exact integers)
    pad = np.pad(bits.astype(np.int32), ((ry + 1, ry), (rx + 1, rx)))
    c = pad.cumsum(0).cumsum(1)
    cnt = (c[size:size + h, width:width + w] - c[:h, width:width + w]
           - c[size:size + h, :w] + c[:h, :w])
    return cnt >= need


def temporal_vote(history: Iterable[np.ndarray], need: int) -> np.ndarray:
    """k-of-N vote over the binary frames held (``min(need, len)`` at start-up)."""
    history = list(history)
    k = min(need, len(history))
    return np.sum(history, axis=0) >= k


class _Smoother:
    """Spatial majority, then the temporal vote.

    ``row_ok`` (per row) says whether the row could detect at all in this
    frame (rows without floor cannot before the first yaw estimate); the vote
    of a row needs ``min(k, frames in the history in which the row was ok)``
    (hardware: one flag bit per stored frame and a per-row class).
    """

    def __init__(self, params: ObstacleParams):
        self.p = params
        self.history: deque = deque(maxlen=params.temporal_frames)
        self.ok: deque = deque(maxlen=params.temporal_frames)

    def __call__(self, cand: np.ndarray, valid: np.ndarray, row_ok: np.ndarray):
        maj = majority(cand, self.p.spatial_size, self.p.spatial_min, self.p.spatial_width)
        self.history.append(maj)
        self.ok.append(np.asarray(row_ok, bool))
        need = np.minimum(self.p.temporal_min, np.sum(self.ok, axis=0))   # per row
        votes = np.sum(self.history, axis=0)
        return (votes >= np.maximum(need, 1)[:, None]) & (need > 0)[:, None] & valid, maj


def _check_input(v, valid, shape, dtype_int: bool):
    v = np.asarray(v)
    valid = np.asarray(valid, dtype=bool)
    if v.shape != shape or valid.shape != shape:
        raise ValueError(f"flow plane and valid must be {shape[1]}x{shape[0]}, "
                         f"got {v.shape} and {valid.shape}")
    if dtype_int and not np.issubdtype(v.dtype, np.integer):
        raise ValueError(f"the integer model takes integer s4.8 flow, not {v.dtype}")
    return v, valid


# --------------------------------------------------------------------------
# Float model
# --------------------------------------------------------------------------

class _FloatRowGeometry:
    """What the float detectors share: the camera, the image size, the parameters,
    each column's ``x - cx`` and each row's ``s_j`` (px), and the rows with floor
    (``s_j > s_min_px``).  A subclass gives :meth:`reset` (called here) and ``step``."""

    def __init__(self, camera: Camera, width: int, height: int,
                 params: ObstacleParams | None = None):
        self.camera, self.W, self.H = camera, int(width), int(height)
        self.p = params or ObstacleParams()
        self.x = np.arange(self.W) - camera.cx
        self.s = camera.s_rows(self.H)
        self.floor = self.s > self.p.s_min_px
        self.reset()


class FloatObstacleModel(_FloatRowGeometry):
    """The reference detector in px/frame floats (same structure as the integer one).

    Parameters
    ----------
    camera : Camera
    width, height : int
        Image size.
    params : ObstacleParams, optional
    """

    kind = "float"

    def reset(self):
        self.rho_prev: float | None = None
        self.k_prev: float | None = None
        self.smooth = _Smoother(self.p)

    def step(self, v, valid) -> ObstacleFrame:
        """Process one frame: ``v`` (H, W) px/frame, ``valid`` (H, W) bool."""
        p, H, W, x, s, f = self.p, self.H, self.W, self.x, self.s, self.camera.focal_px
        v, valid = _check_input(v, valid, (H, W), False)
        v = v.astype(np.float64)
        if p.prefilter_taps != (1,):
            v = prefilter_float(v, p.prefilter_taps)
        n_min = p.min_inliers * W
        rows = {k: np.zeros(H) for k in ("prior", "prior_slope", "n_valid", "n_inliers",
                                         "confidence", "slope_fit", "rho", "slope",
                                         "offset", "norm", "noise")}
        rows["trusted"] = np.zeros(H, bool)
        rows["reacquired"] = np.zeros(H, bool)
        rows["capped"] = np.zeros(H, bool)
        rows["enabled"] = np.zeros(H, bool)
        cand = np.zeros((H, W), bool)
        res = np.zeros((H, W))
        sig = p.sigma_px
        seed = p.noise_seed_px
        seed_den = n_min / W * (f / 2) ** 2
        if self.rho_prev is None:
            num = den = 0.0
        else:
            num, den = self.rho_prev * seed_den, seed_den
        rho0 = num / den if den > 0 else 0.0
        rho_hist = [rho0, rho0]        # rho_{j-2}, rho_{j-1}
        off_hist = [None, None]        # off_{j-2}, off_{j-1} (None: no floor)
        noise_hist = [seed, seed]      # N_{j-2}, N_{j-1}
        na = nb = 0.0                  # running noise sums
        rsum = [None] * H              # each fitted row's residual noise sums
        k_model = self.k_prev
        last_floor = None
        yn = yd = kn = kd = 0.0
        for j in range(H):
            vj, ok = v[j], valid[j]
            fl = bool(self.floor[j])
            if last_floor is not None and fl != last_floor:      # the horizon
                na = nb = 0.0
                noise_hist = [seed, seed]
            last_floor = fl
            if not fl and not p.sky_fit:
                rho_use = self.rho_prev
                if rho_use is not None:
                    r = vj - rho_use * s[j] * x
                    res[j] = r
                    if p.no_floor_rows == "motion":
                        cand[j] = ok & (np.abs(r) > p.threshold * sig)
                    rows["slope"][j] = rho_use * s[j]
                rho_hist = [rho_hist[1], num / den if den > 0 else 0.0]
                off_hist = [off_hist[1], None]
                continue
            # 1. prior from row j-2 (none above the horizon)
            o2 = off_hist[0]
            P = o2 * (s[j] / s[j - 2]) ** 2 if fl and o2 is not None else 0.0
            Bp = rho_hist[0] * s[j]
            Dp = max(P, 0.0) + sig
            sg = 1.0 if fl else -1.0                 # obstacles: up (floor), rising (sky)
            e = sg * (vj - P - Bp * x)
            lo = max(p.gate_below * Dp, p.gate_noise * noise_hist[0])
            inl = ok & (e >= -lo) & (e <= p.gate_above * Dp)
            rows["prior"][j], rows["prior_slope"][j] = P, Bp
            # 2. accumulate
            n, nv = int(inl.sum()), int(ok.sum())
            rows["n_valid"][j], rows["n_inliers"][j] = nv, n
            trusted = n >= n_min
            num, den = p.slope_decay * num, p.slope_decay * den
            na, nb = p.noise_decay * na, p.noise_decay * nb
            if trusted:
                xs, vs = x[inl], vj[inl]
                sx, sxx, sv, sxv = xs.sum(), (xs * xs).sum(), vs.sum(), (xs * vs).sum()
                b = (n * sxv - sx * sv) / (n * sxx - sx * sx)
                c = n / W
                num += c * b * s[j]
                den += c * s[j] ** 2
                rows["slope_fit"][j], rows["confidence"][j] = b, c
            if j >= 2 and rsum[j - 2] is not None and bool(self.floor[j - 2]) == fl:
                na += rsum[j - 2][0]                 # row j-2's residual, on this side
                nb += rsum[j - 2][1]
            noise = na / nb if nb > 0 else seed
            noise_hist = [noise_hist[1], noise]
            rho_j = num / den if den > 0 else 0.0
            beta = rho_j * s[j]
            if not fl:
                off = 0.0
            elif trusted:
                off = (sv - beta * sx) / n
            elif nv >= n_min:
                off = (vj[ok].sum() - beta * x[ok].sum()) / nv
                rows["reacquired"][j] = True
            else:
                off = P
            if fl and p.offset_cap and k_model is not None and k_model > 0:
                cap = p.offset_cap * k_model * s[j] ** 2
                rows["capped"][j] = off > cap
                off = min(off, cap)
            if fl and trusted and off <= p.trust_max_offset_px:
                yn += c * b * s[j]
                yd += c * s[j] ** 2
                kn += c * off * s[j] ** 2
                kd += c * s[j] ** 4
            r = sg * (vj - off - beta * x)
            res[j] = r
            rsum[j] = (2 * float(np.maximum(-r[ok], 0).sum()), int(ok.sum()))
            if fl:
                D = p.parallax_scale * max(off, 0.0) + sig + p.noise_scale * noise
                enabled = (p.parallax_min == 0 or off > p.parallax_min * noise) and \
                    (p.consistency == 0 or k_model is None
                     or off >= p.consistency * k_model * s[j] ** 2)
                if enabled:
                    cand[j] = ok & (r > p.threshold * D)
            else:
                D = sig + p.sky_noise_scale * noise
                enabled = p.no_floor_rows == "motion"
                if enabled:
                    cand[j] = ok & (r > p.threshold * D)
            rows["trusted"][j], rows["enabled"][j], rows["noise"][j] = trusted, enabled, noise
            rows["rho"][j], rows["slope"][j], rows["offset"][j], rows["norm"][j] = rho_j, beta, off, D
            rho_hist = [rho_hist[1], rho_j]
            off_hist = [off_hist[1], off if fl else None]
        row_ok = np.ones(H, bool) if p.sky_fit else self.floor | (self.rho_prev is not None)
        if yd > 0:
            self.rho_prev = yn / yd
        self.k_prev = kn / kd if kd > 0 else None
        yaw = None if self.rho_prev is None else -self.rho_prev * f
        speed = kn / kd * f * self.camera.height_m if kd > 0 else None
        mask, maj = self.smooth(cand, valid, row_ok)
        return ObstacleFrame(mask, cand, maj, res, yaw, speed, rows)

    def run(self, fields: Iterable) -> Iterator[ObstacleFrame]:
        """``fields``: iterable of ``(v, valid)``; yields one result per field."""
        for v, valid in fields:
            yield self.step(v, valid)


# --------------------------------------------------------------------------
# Integer model
# --------------------------------------------------------------------------

class IntegerObstacleModel:
    """The bit-exact integer detector (the hardware's contract).

    No floats after elaboration: the constants below are computed once from the
    camera (and may use floats); every per-pixel, per-row and per-frame value is
    an integer, with the widths of :meth:`widths`.

    Formats (``uN`` / ``sN``: unsigned / two's-complement N bits):

    * input ``V``: the flow core's ``v`` in s4.8 (1/256 px/frame), saturated to
      s12 (the ``paper`` core's output range is [-2048, 1792]); ``valid``.
    * ``X_i = 2 i - round(2 cx)``: column in half pixels.
    * ``S_j = round(16 s_j)``: ``s`` in 1/16 px (ROM); a row has floor when
      ``S_j > round(16 s_min)``.  ``Q_j = round(2^16 (s_j / s_{j-2})^2)`` (ROM,
      0 when row ``j-2`` has no floor); ``Sq_j = round_shift(S_j, 2)`` (``s`` in
      1/4 px, for the speed estimate).
    * ``SIG = round(256 sigma)`` (2); ``N_MIN =
      ceil(min_inliers W)``; ``NOISE_SEED = round(1024 noise_seed_px)``.
    * slopes ``B`` in 2^-20 px/px, s20; ``rho`` ``R`` in 2^-28 /px, s24;
      offsets in s4.8, s13.
    * rotation of pixel i: ``rot = round_shift(B X_i, 13)`` (s4.8).

    Row ``j`` (all divisions :func:`round_div`, all shifts round half up):

    * prior: ``P = round_shift(off_{j-2} Q_j, 16)`` (0 without floor at
      ``j-2``), ``Bp = sat20(round_shift(R_{j-2} S_j, 12))``,
      ``Dp = max(P, 0) + SIG``;
      ``e = V - P - round_shift(Bp X, 13)``; inlier: ``16 e >= lo`` and
      ``16 e <= 5 Dp`` (``lo`` below).
    * sums over inliers ``n, SX, SXX, SV, SXV`` and over all valid pixels
      ``na, SXa, SVa``; trusted when ``n >= N_MIN``.
    * trusted: ``B = sat20(round_div((n SXV - SX SV) 2^13, n SXX - SX^2))``;
      ``num = num - (num >> DS) + n B S_j``, ``den = den - (den >> DS) + n S_j^2``
      (untrusted: decay only; ``DS`` = 1, 2, 3 for ``slope_decay`` 1/2, 3/4, 7/8);
      ``R_j = sat24(round_div(num 2^12, den))`` (0 if ``den = 0``);
      ``beta = sat20(round_shift(R_j S_j, 12))``.
    * ``off = sat13(round_div(SV 2^13 - beta SX, n 2^13))`` (trusted), the same
      over ``na, SXa, SVa`` when ``na >= N_MIN`` (re-acquired), else ``P``;
      then (floor rows, ``K_prev > 0`` known) ``off = min(off,
      round_shift(CAP round_shift(K_prev Sq_j^2, 20), 2))``, ``CAP`` = 4x
      ``offset_cap``.
    * ``D = round_shift(max(off, 0), PS) + SIG + round_shift(NK N, 4)`` (``PS`` = 1:
      ``parallax_scale`` 1/2); ``r = V - off -
      round_shift(beta X, 13)``; candidate: ``en and valid and 2 r > D`` with
      ``en = 16 off > PK N and (K_prev unknown or 16 off >= CONS
      round_shift(K_prev Sq_j^2, 20))``.
    * noise (every fitted row): the gate's ``lo`` is ``-max(GATE_LO Dp,
      GN N_{j-2})`` (``N_{j-2}`` = ``NOISE_SEED`` for the first two rows of the
      frame and of each side of the horizon); each fitted row's residual
      noise sums ``a_j = sum max(-r', 0)`` and ``m_j`` (the count) over its
      valid pixels, ``r'`` the residual below (mirrored without floor);
      running sums (restarted at the frame start and at the horizon) ``A = A
      - (A >> 2) + a_{j-2}``, ``Bn = Bn - (Bn >> 2) + m_{j-2}`` (row ``j - 2``'s
      terms only when it is on row ``j``'s side of the horizon); ``N =
      min(round_div(A << 3, Bn), 2^14 - 1)`` in 2^-10 px/frame, ``NOISE_SEED``
      while ``Bn = 0``.  ``GN, NK, PK`` = 4x ``gate_noise,
      noise_scale, parallax_min`` (quarter steps), ``CONS`` = 16x
      ``consistency``.
    * rows without floor, ``sky_fit``: the same fit with ``P = 0``, the gate
      mirrored (inliers ``-GATE_HI Dp <= 16 e <= lo``), ``off = 0``; ``r' = -(V - round_shift(beta X,
      13))``, ``D = SIG + round_shift(SK N, 4)``, candidate ``valid and 2 r' >
      D`` (``no_floor_rows = "motion"``).  Without ``sky_fit`` (the old
      design): ``beta = sat20(round_shift(R_prev S_j, 12))``, ``r = V -
      round_shift(beta X, 13)``, candidate ``valid and |2 r| > SIG`` (none
      while ``R_prev`` is unknown).
    * seed of each frame: ``den = N_MIN * round(8 f)^2``,
      ``num = round_shift(R_prev den, 12)`` (0, 0 on the first frame).

    Frame end (trusted rows with ``off <= 256``): ``yn += n B S_j``,
    ``yd += n S_j^2``, ``kn += n off Sq_j^2``, ``kd += n Sq_j^4``;
    ``R_prev = sat24(round_div(yn 2^12, yd))`` (kept when ``yd = 0``);
    ``K = round_div(kn 2^20, kd)`` (2^-24 /px/frame: off is in 2^-8 px, Sq^2 in
    2^-4 px^2).  Reported (outside the datapath): yaw ``= -R_prev f / 2^28`` rad/frame, speed ``= K f h / 2^24``
    m/frame.
    """

    kind = "fixed"
    SF = 4            # fraction bits of S
    B_F = 20          # fraction bits of slopes
    RHO_F = 28        # fraction bits of rho
    B_BITS = 20
    RHO_BITS = 24
    OFF_BITS = 13
    V_BITS = 12
    Q_F = 16
    K_F = 24
    N_F = 2           # extra fraction bits of the noise N (2^-10 px/frame)
    N_BITS = 14       # N is saturated to u14 (16 px/frame)
    NOISE_MAX = (1 << N_BITS) - 1

    def __init__(self, camera: Camera, width: int, height: int,
                 params: ObstacleParams | None = None):
        self.camera, self.W, self.H = camera, int(width), int(height)
        self.p = p = params or ObstacleParams()
        # ---- elaboration constants (floats allowed here only) ----
        self.C2 = int(math.floor(2 * camera.cx + 0.5))
        self.X = 2 * np.arange(self.W, dtype=np.int64) - self.C2
        s = camera.s_rows(self.H)
        self.S = np.floor(16 * s + 0.5).astype(np.int64)
        self.S_MIN = int(math.floor(16 * p.s_min_px + 0.5))
        self.floor = self.S > self.S_MIN
        self.Sq = round_shift(self.S, 2)
        self.Q = np.zeros(self.H, np.int64)
        for j in range(2, self.H):
            if self.floor[j] and self.floor[j - 2]:
                self.Q[j] = int(math.floor((s[j] / s[j - 2]) ** 2 * (1 << self.Q_F) + 0.5))
        self.SIG = int(math.floor(p.sigma_px * 256 + 0.5))
        self.N_MIN = int(math.ceil(p.min_inliers * self.W - 1e-9))
        self.GATE_LO = int(round(p.gate_below * 16))
        self.GATE_HI = int(round(p.gate_above * 16))
        self.DECAY_SHIFT = {0.75: 2, 0.5: 1, 0.875: 3}.get(p.slope_decay)
        if self.DECAY_SHIFT is None:
            raise ValueError("the integer model's slope decay must be 1/2, 3/4 or 7/8")
        self.OFF_MAX = int(math.floor(p.trust_max_offset_px * 256 + 0.5))
        self.SEED_DEN = self.N_MIN * int(math.floor(8 * camera.focal_px + 0.5)) ** 2
        q4 = lambda x: int(math.floor(4 * x + 0.5))  # noqa: E731 (quarter steps)
        self.GATE_N = q4(p.gate_noise)
        self.NOISE_K, self.SKY_K, self.PARALLAX_K = q4(p.noise_scale), q4(p.sky_noise_scale), \
            q4(p.parallax_min)
        self.CONS = int(math.floor(16 * p.consistency + 0.5))
        self.CAP = q4(p.offset_cap)
        self.PAR_SHIFT = {1: 0, 0.5: 1, 0.25: 2}[p.parallax_scale]
        self.NOISE_SEED = int(math.floor(p.noise_seed_px * (1 << (8 + self.N_F)) + 0.5))
        self.NOISE_SHIFT = {0.0: 0, 0.5: 1, 0.75: 2, 0.875: 3}[p.noise_decay]
        self.reset()

    def reset(self):
        self.R_prev: int | None = None
        self.K: int | None = None
        self.smooth = _Smoother(self.p)

    # -- widths for the hardware ------------------------------------------------
    def widths(self) -> dict:
        """Bit widths (two's complement unless named ``n``) of the row and frame
        accumulators for this image size, from the extreme input values."""
        W, vmax = self.W, 1 << (self.V_BITS - 1)
        xmax = int(np.abs(self.X).max())
        smax = int(np.abs(self.S).max())
        bmax = 1 << (self.B_BITS - 1)
        b = lambda m: signed_bits_for(-m, m)  # noqa: E731
        return {
            "n": W.bit_length(), "SX": b(W * xmax), "SXX": b(W * xmax * xmax),
            "SV": b(W * vmax), "SXV": b(W * xmax * vmax),
            "slope_num": b(2 * W * W * xmax * vmax << 13),
            "slope_den": b(W * W * xmax * xmax),
            "num": b(4 * W * bmax * smax), "den": b(4 * W * smax * smax + self.SEED_DEN),
            "yaw_num": b(self.H * W * bmax * smax), "yaw_den": b(self.H * W * smax * smax),
            "speed_num": b(self.H * W * (1 << (self.OFF_BITS - 1)) * int(self.Sq.max()) ** 2),
            "speed_den": b(self.H * W * int(self.Sq.max()) ** 4),
            "rotation": b(round_shift(bmax * xmax, 13)),
            "residual": b(vmax + (1 << (self.OFF_BITS - 1)) + round_shift(bmax * xmax, 13)),
        }

    # -- one frame ------------------------------------------------------------
    def step(self, v, valid) -> ObstacleFrame:
        """Process one frame: ``v`` (H, W) integer s4.8, ``valid`` (H, W) bool."""
        H, W, X, S = self.H, self.W, self.X, self.S
        p = self.p
        v, valid = _check_input(v, valid, (H, W), True)
        V = saturate(v.astype(np.int64), self.V_BITS)
        if p.prefilter_taps != (1,):
            V = saturate(prefilter_v(V, p.prefilter_taps), self.V_BITS)
        SIG, NM = self.SIG, self.N_MIN
        ds, ns = self.DECAY_SHIFT, self.NOISE_SHIFT
        names = ("prior", "prior_slope", "n_valid", "n_inliers", "slope_fit", "rho",
                 "slope", "offset", "norm", "noise")
        rows = {k: np.zeros(H, np.int64) for k in names}
        rows["trusted"] = np.zeros(H, bool)
        rows["reacquired"] = np.zeros(H, bool)
        rows["capped"] = np.zeros(H, bool)
        rows["enabled"] = np.zeros(H, bool)
        cand = np.zeros((H, W), bool)
        res = np.zeros((H, W), np.int64)
        if self.R_prev is None:
            num = den = 0
        else:
            den = self.SEED_DEN
            num = int(round_shift(self.R_prev * den, 12))
        R_cur = round_div(num << 12, den) if den > 0 else 0
        rho_hist = [R_cur, R_cur]        # R_{j-2}, R_{j-1}
        off_hist = [None, None]          # off_{j-2}, off_{j-1}
        seed = self.NOISE_SEED
        noise_hist = [seed, seed]        # N_{j-2}, N_{j-1}
        na = nb = 0                      # running noise sums
        rsum = [None] * H                # each fitted row's residual noise sums
        K_model = self.K
        last_floor = None
        yn = yd = kn = kd = 0
        for j in range(H):
            Vj, ok = V[j], valid[j]
            Sj = int(S[j])
            fl = bool(self.floor[j])
            if last_floor is not None and fl != last_floor:      # the horizon
                na = nb = 0
                noise_hist = [seed, seed]
            last_floor = fl
            if not fl and not p.sky_fit:
                if self.R_prev is not None:
                    beta = int(saturate(round_shift(self.R_prev * Sj, 12), self.B_BITS))
                    r = Vj - round_shift(beta * X, 13)
                    res[j] = r
                    if p.no_floor_rows == "motion":
                        cand[j] = ok & (np.abs(2 * r) > SIG)
                    rows["slope"][j] = beta
                rho_hist = [rho_hist[1], R_cur]
                off_hist = [off_hist[1], None]
                continue
            # prior from row j-2 (none above the horizon)
            o2 = off_hist[0]
            P = int(round_shift(o2 * int(self.Q[j]), self.Q_F)) if fl and o2 is not None else 0
            Bp = int(saturate(round_shift(rho_hist[0] * Sj, 12), self.B_BITS))
            Dp = max(P, 0) + SIG
            e = Vj - P - round_shift(Bp * X, 13)
            lo = max(self.GATE_LO * Dp, self.GATE_N * noise_hist[0])
            hi = self.GATE_HI * Dp
            if fl:
                inl = ok & (16 * e >= -lo) & (16 * e <= hi)
            else:                            # mirrored: obstacles rise above the horizon
                inl = ok & (16 * e >= -hi) & (16 * e <= lo)
            rows["prior"][j], rows["prior_slope"][j] = P, Bp
            # accumulators (Python ints: exact)
            n, na_v = int(inl.sum()), int(ok.sum())
            rows["n_valid"][j], rows["n_inliers"][j] = na_v, n
            trusted = n >= NM
            num -= num >> ds
            den -= den >> ds
            na = na - (na >> ns) if ns else 0
            nb = nb - (nb >> ns) if ns else 0
            if trusted:
                Xi, Vi = X[inl], Vj[inl]
                SX, SXX = int(Xi.sum()), int((Xi * Xi).sum())
                SV, SXV = int(Vi.sum()), int((Xi * Vi).sum())
                B = int(saturate(round_div((n * SXV - SX * SV) << 13, n * SXX - SX * SX),
                                 self.B_BITS))
                num += n * B * Sj
                den += n * Sj * Sj
                rows["slope_fit"][j] = B
            if j >= 2 and rsum[j - 2] is not None and bool(self.floor[j - 2]) == fl:
                na += rsum[j - 2][0]             # row j-2's residual, on this side
                nb += rsum[j - 2][1]
            if nb > 0:
                noise = min(round_div(na << (self.N_F + 1), nb), self.NOISE_MAX)
            else:
                noise = seed
            noise_hist = [noise_hist[1], noise]
            R_cur = int(saturate(round_div(num << 12, den), self.RHO_BITS)) if den > 0 else 0
            beta = int(saturate(round_shift(R_cur * Sj, 12), self.B_BITS))
            if not fl:
                off = 0
            elif trusted:
                off = round_div((SV << 13) - beta * SX, n << 13)
            elif na_v >= NM:
                SXa, SVa = int(X[ok].sum()), int(Vj[ok].sum())
                off = round_div((SVa << 13) - beta * SXa, na_v << 13)
                rows["reacquired"][j] = True
            else:
                off = P
            off = int(saturate(off, self.OFF_BITS))
            if fl and self.CAP and K_model is not None and K_model > 0:
                cap = int(round_shift(self.CAP * self.model_offset(K_model, j), 2))
                rows["capped"][j] = off > cap
                off = min(off, cap)
            if fl and trusted and off <= self.OFF_MAX:
                yn += n * B * Sj
                yd += n * Sj * Sj
                sp2 = int(self.Sq[j]) ** 2
                kn += n * off * sp2
                kd += n * sp2 * sp2
            r = Vj - off - round_shift(beta * X, 13)
            if fl:
                D = int(round_shift(max(off, 0), self.PAR_SHIFT)) + SIG + \
                    int(round_shift(self.NOISE_K * noise, 4))
                enabled = (self.PARALLAX_K == 0 or 16 * off > self.PARALLAX_K * noise) and \
                    (self.CONS == 0 or K_model is None
                     or 16 * off >= self.CONS * self.model_offset(K_model, j))
            else:
                r = -r
                D = SIG + int(round_shift(self.SKY_K * noise, 4))
                enabled = p.no_floor_rows == "motion"
            res[j] = r
            rsum[j] = (int(np.maximum(-r[ok], 0).sum()), int(ok.sum()))
            if enabled:
                cand[j] = ok & (2 * r > D)
            rows["trusted"][j], rows["enabled"][j], rows["noise"][j] = trusted, enabled, noise
            rows["rho"][j], rows["slope"][j], rows["offset"][j], rows["norm"][j] = R_cur, beta, off, D
            rho_hist = [rho_hist[1], R_cur]
            off_hist = [off_hist[1], off if fl else None]
        row_ok = np.ones(H, bool) if p.sky_fit else self.floor | (self.R_prev is not None)
        if yd > 0:
            self.R_prev = int(saturate(round_div(yn << 12, yd), self.RHO_BITS))
        self.K = round_div(kn << 20, kd) if kd > 0 else None
        mask, maj = self.smooth(cand, valid, row_ok)
        return ObstacleFrame(mask, cand, maj, res, self.yaw_of(self.R_prev),
                             self.speed_of(self.K), rows,
                             raw={"rho": self.R_prev, "speed_k": self.K})

    def model_offset(self, K: int, j: int) -> int:
        """The ground model's offset of row ``j`` for a frame estimate ``K``:
        ``round_shift(K Sq_j^2, 20)`` (s4.8, as ``off``)."""
        return int(round_shift(K * int(self.Sq[j]) ** 2, 20))

    # -- reporting (outside the datapath) ------------------------------------
    def yaw_of(self, R: int | None) -> float | None:
        """Yaw (rad/frame, positive = right) of an integer rho."""
        return None if R is None else -R * self.camera.focal_px / (1 << self.RHO_F)

    def speed_of(self, K: int | None) -> float | None:
        """Speed (m/frame) of an integer K (2^-24 /px/frame)."""
        return None if K is None else K * self.camera.focal_px * self.camera.height_m / (1 << self.K_F)

    def run(self, fields: Iterable) -> Iterator[ObstacleFrame]:
        """``fields``: iterable of ``(v s4.8, valid)``; yields one result per field."""
        for v, valid in fields:
            yield self.step(v, valid)


def obstacle_model(kind: str, camera: Camera, width: int, height: int,
                   params: ObstacleParams | None = None):
    """``"float"`` -> :class:`FloatObstacleModel`, ``"fixed"`` -> :class:`IntegerObstacleModel`."""
    if kind == "float":
        return FloatObstacleModel(camera, width, height, params)
    if kind == "fixed":
        return IntegerObstacleModel(camera, width, height, params)
    raise ValueError(f"unknown obstacle model {kind!r} (known: {', '.join(OBSTACLE_MODELS)})")


def quantise_flow(v_px) -> np.ndarray:
    """px/frame floats to the flow core's s4.8 integers (round half up, s12)."""
    q = np.floor(np.asarray(v_px, dtype=np.float64) * (1 << V_FRAC_BITS) + 0.5)
    return saturate(q.astype(np.int64), IntegerObstacleModel.V_BITS)
