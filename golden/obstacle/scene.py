"""Synthetic ground-vehicle scenes with exact optical flow and obstacle masks.

A pinhole camera rides on a vehicle that drives over a flat, textured floor
among box-shaped obstacles.  Every frame is ray cast per (sub)pixel with
vectorised numpy, anti-aliased by supersampling, and comes with the exact
motion field and the exact obstacle mask, so that the optical-flow core and
the obstacle detector of the spec (section 4) can be measured against ground
truth.

Coordinate conventions
----------------------
*World*: ``X`` right, ``Y`` up, ``Z`` forward (the vehicle's heading at frame
0), in metres; the floor is the plane ``Y = 0``.

*Vehicle*: at frame ``t`` the vehicle is at ``(X_t, Z_t)`` with heading
``psi_t`` (radians, measured from ``+Z`` towards ``+X``, so a positive
heading change is a turn to the **right**).  The camera is on the vehicle's
vertical axis of rotation, ``height_m`` above the floor.

*Camera*: ``x`` right, ``y`` down, ``z`` along the optical axis, which is
pitched **down** by ``pitch_deg`` (positive = looking down) from the vehicle's
forward direction; no roll.  Pixel ``(row i, column j)`` has its centre at
image coordinates ``(j, i)``; the principal point ``(cx, cy)`` is in the same
coordinates (default: the image centre ``((W-1)/2, (H-1)/2)``).  A point with
camera coordinates ``(xc, yc, zc)`` is imaged at
``(cx + f*xc/zc, cy + f*yc/zc)``.

Motion
------
Between frame ``t`` and ``t + 1`` the vehicle drives along a circular arc
(a unicycle with constant speed and yaw rate): it travels ``speed[t]`` metres
along the arc while its heading turns by ``yaw[t]`` radians about the vertical
axis through the camera (positive = right).  With constant speed and yaw
this is a constant-velocity rigid motion, the one the spec's ground-plane
model linearises.  ``speed`` and ``yaw`` are numbers or one value per frame;
value ``t`` is the motion *from frame t to frame t+1*; the motion from frame
-1 to 0 repeats value 0 (frames -1 and ``frames`` exist only to define the
flow at the first and last frame; they are never rendered).

Flow convention (central difference)
------------------------------------
The flow at frame ``t`` and pixel ``p`` is::

    flow_t(p) = (proj_{t+1}(P) - proj_{t-1}(P)) / 2

where ``P`` is the (static) world point that the centre of ``p`` sees at frame
``t`` and ``proj_k`` projects into the camera of frame ``k``.  This is what a
derivative-based estimator whose temporal derivative filter is centred on
frame ``t`` measures; it equals the instantaneous image velocity at ``t`` up
to third-order terms (relative error about ``(speed / distance)**2``).
Occlusion is ignored: a point keeps its flow even if it is hidden at
``t - 1`` or ``t + 1``.  ``u`` points right and ``v`` points down, in pixels
per frame.

Ground-plane model
------------------
For a floor point at image coordinates ``(x, y)`` relative to the principal
point, with ``s(y) = y cos(theta) + f sin(theta)``, speed ``V`` and yaw rate
``w`` (positive = right), the instantaneous flow is (:func:`ground_plane_flow`)::

    v(x, y) = (V / (f h)) s(y)^2 - (w / f) s(y) x                    (spec, section 4)
    u(x, y) = (V cos(theta) / (f h)) s(y) x - w (f cos(theta) - y sin(theta) + x^2 cos(theta) / f)

Turning right (``w > 0``) makes the scene move left (``u < 0``) and, right of
the principal point (``x > 0``), up (``v < 0``).

Surfaces and texture
--------------------
* Floor (``Y = 0``): a seeded, band-limited "pink" random texture: the sum of
  ``12`` octaves of isotropic band-pass noise with wavelengths from 8 mm to
  16 m, equal contrast per octave, each octave randomly rotated and shifted.
  The coarse octaves keep strong gradients at grazing angles near the horizon.
  Anti-aliasing: per sub-sample, the footprint on the surface (the exact
  image Jacobian of the hit point) is filtered like a GPU's anisotropic
  filter: each octave is averaged over up to 8 taps along the footprint's long
  side, and faded out (mip-map style) where its wavelength falls below four
  times the remaining footprint, so nothing finer than the Nyquist limit of
  the taps is ever sampled; then ``supersample**2`` sub-samples are averaged
  per pixel (a box filter).  Horizontal detail thus survives at grazing
  angles, where the footprint is long along the depth direction.
* Boxes: axis-aligned in the world, standing on the floor; each its own
  texture (8 octaves, 5 mm to 0.64 m), its own mean grey, and a per-face
  shading (front/back 1.0, sides 0.8, top 1.15) so that edges show.
* Above the horizon: by default a uniform mid-grey sky (grey 128, the floor's
  mean, so the horizon does not make an edge) at infinity; its flow is that of
  a point at infinity (rotation only) and it is neither floor nor obstacle.
  Optionally (``backdrop_m``) a textured vertical wall at world ``Z =
  backdrop_m``; the wall is at a finite distance, so it is *not* floor (its
  flow does not follow the ground-plane model) and it is not an obstacle in
  the mask either; :func:`pixel_geometry` labels it separately.  Or
  (``background="far"``) a textured background at infinity (10 octaves on
  the azimuth and the tangent of the elevation, as seen on a cylinder of
  30 m that travels with the camera): its flow is still rotation only.
* Other floors (``floor_texture``): fine, coarse, low contrast, and two
  directional ones, grass (streaks along the direction of travel) and
  tarmac (grain, faint streaks across, stains); see :class:`SceneParams`.
* Camera: optional Gaussian noise (``noise_std`` grey levels) and a
  per-frame gain flicker (``gain_flicker``), both seeded per frame.

Ready-made scenes are in :data:`SCENES` (see :func:`scene_params`);
scenes drawn from parameter ranges with a seed are in
:mod:`ridgeflow.golden.obstacle.families`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Iterator, NamedTuple

import cv2
import numpy as np

__all__ = [
    "Box", "SceneParams", "SCENES", "scene_params", "scene_names", "default_camera",
    "LABEL_SKY", "LABEL_FLOOR", "LABEL_WALL", "LABEL_BOX0", "SKY_GREY",
    "FLOOR_TEXTURES", "BACKGROUNDS",
    "camera_poses", "camera_rotation", "project", "pixel_geometry",
    "PixelGeometry", "motion_field", "ground_plane_flow", "render_image",
    "render_frame", "iter_scene", "render_scene", "camera_info", "write_scene",
]

#: Labels of :func:`pixel_geometry`: sky (nothing hit), floor, backdrop wall,
#: and box ``i`` is ``LABEL_BOX0 + i``.
LABEL_SKY = 0
LABEL_FLOOR = 1
LABEL_WALL = 2
LABEL_BOX0 = 3

#: Grey level of the sky and mean grey of the floor and wall.
SKY_GREY = 128.0

#: Floor textures of :class:`SceneParams` (``floor_texture``).
FLOOR_TEXTURES = ("pink", "fine", "coarse", "low_contrast", "grass", "tarmac")
#: Backgrounds above the horizon (``background``).
BACKGROUNDS = ("sky", "far")

# Texture constants.
_TILE = 256                  # texels per side of one band-pass noise tile
_TILE_KC = 12.0              # centre frequency of a tile, cycles per tile
_N_TILES = 8
_FLOOR_OCTAVES = (0.008, 12)  # (shortest nominal wavelength in m, octaves)
_BOX_OCTAVES = (0.005, 8)
_WALL_OCTAVES = (0.02, 10)
_FLOOR_CONTRAST = 40.0       # std of the grey level with all octaves present
_BOX_CONTRAST = 32.0
_MAX_TAPS_LOG2 = 3          # up to 8 anisotropic texture taps
_FACE_SHADE = {0: 0.8, 1: 1.15, 2: 1.0}   # by axis of the face normal: X, Y, Z


# --------------------------------------------------------------------------
# Parameters and validation
# --------------------------------------------------------------------------

def _is_number(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _finite(name: str, x) -> float:
    if not _is_number(x) or not math.isfinite(x):
        raise ValueError(f"{name} must be a finite number, not {x!r}")
    return float(x)


def _positive(name: str, x) -> float:
    if not _is_number(x) or not math.isfinite(x) or x <= 0:
        raise ValueError(f"{name} must be a positive finite number, not {x!r}")
    return float(x)


def _int_in(name: str, x, lo: int, hi: int | None = None) -> int:
    ok = isinstance(x, numbers.Integral) and not isinstance(x, bool)
    if ok:
        x = int(x)
        ok = x >= lo and (hi is None or x <= hi)
    if not ok:
        rng = f">= {lo}" if hi is None else f"in {lo}..{hi}"
        raise ValueError(f"{name} must be an integer {rng}, not {x!r}")
    return x


@dataclass(frozen=True)
class Box:
    """A box-shaped obstacle standing on the floor, axis-aligned in the world.

    Parameters
    ----------
    x, z : float
        World position of the centre of its footprint, metres (``x`` right,
        ``z`` forward of the vehicle's start).
    width, depth, height : float
        Extent along world ``X``, ``Z`` and ``Y`` (up), metres, all positive.
    """

    x: float
    z: float
    width: float
    depth: float
    height: float

    def __post_init__(self):
        for name in ("x", "z"):
            object.__setattr__(self, name, _finite(f"box {name}", getattr(self, name)))
        for name in ("width", "depth", "height"):
            object.__setattr__(self, name, _positive(f"box {name}", getattr(self, name)))

    @property
    def lo(self) -> np.ndarray:
        """Lower corner ``(X, Y, Z)``."""
        return np.array([self.x - self.width / 2, 0.0, self.z - self.depth / 2])

    @property
    def hi(self) -> np.ndarray:
        """Upper corner ``(X, Y, Z)``."""
        return np.array([self.x + self.width / 2, self.height, self.z + self.depth / 2])

    def corners(self) -> np.ndarray:
        """The 8 corners as a ``(8, 3)`` array of world ``(X, Y, Z)``."""
        lo, hi = self.lo, self.hi
        return np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                         for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def _motion_seq(name: str, value, frames: int) -> tuple[float, ...]:
    msg = (f"{name} must be a finite number or a sequence of {frames} finite numbers, "
           f"not {value!r}")
    if _is_number(value):
        if not math.isfinite(value):
            raise ValueError(msg)
        return (float(value),) * frames
    try:
        seq = tuple(value)
    except TypeError:
        raise ValueError(msg) from None
    if len(seq) != frames or not all(_is_number(v) and math.isfinite(v) for v in seq):
        raise ValueError(msg)
    return tuple(float(v) for v in seq)


@dataclass(frozen=True)
class SceneParams:
    """Everything that defines a synthetic scene; validated on construction.

    Parameters
    ----------
    width, height : int
        Image size in pixels (each ``>= 8``).
    frames : int
        Number of frames (``>= 1``).
    height_m : float
        Camera height above the floor, metres (positive).
    pitch_deg : float
        Downward pitch of the optical axis, degrees, in ``(-90, 90)``
        (positive = looking down).
    speed : float or sequence of float
        Distance driven per frame, metres (value ``t``: from frame ``t`` to
        ``t + 1``).  Negative = reversing.
    yaw : float or sequence of float
        Heading change per frame, radians, positive = turning right.
    boxes : sequence of Box
        Obstacles.
    focal_px : float or None
        Focal length in pixels; None: from ``hfov_deg`` and ``width``.
    hfov_deg : float
        Horizontal field of view used when ``focal_px`` is None, degrees in
        ``(0, 180)``.
    cx, cy : float or None
        Principal point in pixel coordinates (pixel centres at integers);
        None: the image centre.
    seed : int
        Seed of the textures (and of the sensor noise).
    supersample : int
        Sub-samples per pixel along each axis (``1..8``); ``S*S`` are averaged.
    backdrop_m : float or None
        None: a uniform grey sky above the horizon; otherwise a textured wall
        at world ``Z = backdrop_m`` (positive).
    noise_std : float
        Standard deviation of additive Gaussian sensor noise, grey levels
        (``>= 0``; default 0).
    floor_texture : str
        The floor's texture (:data:`FLOOR_TEXTURES`): ``"pink"`` (default,
        12 octaves 8 mm to 16 m), ``"fine"`` (4 mm to 0.26 m: nearly uniform
        far away), ``"coarse"`` (6 cm to 7.7 m: weak gradients up close),
        ``"low_contrast"`` (pink at 30 % contrast), ``"grass"`` (fine
        streaks along the direction of travel over weak patches: little
        vertical gradient, the aperture problem for ``v``), ``"tarmac"``
        (fine grain, faint streaks across, low-frequency stains).
    background : str
        Above the horizon, unless a ``backdrop_m`` wall hides it: ``"sky"``
        (uniform grey 128) or ``"far"`` (a texture at infinity, 10 octaves,
        on the viewing direction: its flow is rotation only, like the sky's).
    gain_flicker : float
        Standard deviation of a per-frame multiplicative gain ``1 + g``
        (``g`` Gaussian, seeded per frame; ``>= 0``, default 0): global
        brightness flicker, which breaks brightness constancy.
    """

    width: int = 320
    height: int = 240
    frames: int = 20
    height_m: float = 0.45
    pitch_deg: float = 12.0
    speed: float | tuple[float, ...] = 0.012
    yaw: float | tuple[float, ...] = 0.0
    boxes: tuple[Box, ...] = ()
    focal_px: float | None = None
    hfov_deg: float = 60.0
    cx: float | None = None
    cy: float | None = None
    seed: int = 0
    supersample: int = 4
    backdrop_m: float | None = None
    noise_std: float = 0.0
    floor_texture: str = "pink"
    background: str = "sky"
    gain_flicker: float = 0.0

    def __post_init__(self):
        s = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen)
        s("width", _int_in("width", self.width, 8))
        s("height", _int_in("height", self.height, 8))
        s("frames", _int_in("frames", self.frames, 1))
        s("height_m", _positive("height_m", self.height_m))
        if not _is_number(self.pitch_deg) or not -90 < self.pitch_deg < 90:
            raise ValueError(f"pitch_deg must be a number in (-90, 90), not {self.pitch_deg!r}")
        s("pitch_deg", float(self.pitch_deg))
        for name in ("speed", "yaw"):
            value = getattr(self, name)
            if not _is_number(value):
                s(name, _motion_seq(name, value, self.frames))
            else:
                _motion_seq(name, value, self.frames)
                s(name, float(value))
        try:
            boxes = tuple(self.boxes)
        except TypeError:
            raise ValueError(f"boxes must be a sequence of Box, not {self.boxes!r}") from None
        for b in boxes:
            if not isinstance(b, Box):
                raise ValueError(f"boxes must be a sequence of Box, not {self.boxes!r}")
        s("boxes", boxes)
        if self.focal_px is not None:
            s("focal_px", _positive("focal_px", self.focal_px))
        if not _is_number(self.hfov_deg) or not 0 < self.hfov_deg < 180:
            raise ValueError(f"hfov_deg must be a number in (0, 180), not {self.hfov_deg!r}")
        s("hfov_deg", float(self.hfov_deg))
        for name in ("cx", "cy"):
            if getattr(self, name) is not None:
                s(name, _finite(name, getattr(self, name)))
        s("seed", _int_in("seed", self.seed, 0))
        s("supersample", _int_in("supersample", self.supersample, 1, 8))
        if self.backdrop_m is not None:
            s("backdrop_m", _positive("backdrop_m", self.backdrop_m))
        if not _is_number(self.noise_std) or not math.isfinite(self.noise_std) \
                or self.noise_std < 0:
            raise ValueError(f"noise_std must be a finite number >= 0, not {self.noise_std!r}")
        s("noise_std", float(self.noise_std))
        if self.floor_texture not in FLOOR_TEXTURES:
            raise ValueError(f"floor_texture must be one of {', '.join(FLOOR_TEXTURES)}, "
                             f"not {self.floor_texture!r}")
        if self.background not in BACKGROUNDS:
            raise ValueError(f"background must be one of {', '.join(BACKGROUNDS)}, "
                             f"not {self.background!r}")
        if not _is_number(self.gain_flicker) or not math.isfinite(self.gain_flicker) \
                or not 0 <= self.gain_flicker < 0.5:
            raise ValueError(f"gain_flicker must be a number in [0, 0.5), "
                             f"not {self.gain_flicker!r}")
        s("gain_flicker", float(self.gain_flicker))
        # The camera must stay outside every box (5 cm margin).
        pos, _ = camera_poses(self)
        for i, b in enumerate(self.boxes):
            if self.height_m >= b.height + 0.05:
                continue
            inside = ((np.abs(pos[:, 0] - b.x) < b.width / 2 + 0.05)
                      & (np.abs(pos[:, 2] - b.z) < b.depth / 2 + 0.05))
            if inside.any():
                t = int(np.argmax(inside)) - 1
                raise ValueError(f"the camera enters box {i} at frame {t}")

    # Derived quantities -----------------------------------------------------
    @property
    def f(self) -> float:
        """Focal length in pixels."""
        if self.focal_px is not None:
            return self.focal_px
        return self.width / 2 / math.tan(math.radians(self.hfov_deg) / 2)

    @property
    def principal_point(self) -> tuple[float, float]:
        """``(cx, cy)`` in pixel coordinates."""
        cx = (self.width - 1) / 2 if self.cx is None else self.cx
        cy = (self.height - 1) / 2 if self.cy is None else self.cy
        return cx, cy

    @property
    def theta(self) -> float:
        """Pitch in radians (positive = down)."""
        return math.radians(self.pitch_deg)

    def speeds(self) -> tuple[float, ...]:
        """Speed per frame (value ``t``: motion from frame ``t`` to ``t+1``)."""
        return _motion_seq("speed", self.speed, self.frames)

    def yaws(self) -> tuple[float, ...]:
        """Yaw per frame (value ``t``: heading change from frame ``t`` to ``t+1``)."""
        return _motion_seq("yaw", self.yaw, self.frames)

    def replace(self, **changes) -> "SceneParams":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


# --------------------------------------------------------------------------
# Camera geometry
# --------------------------------------------------------------------------

def _arc(psi0: float, v: float, w: float) -> np.ndarray:
    """World ``(dX, dZ)`` of an arc of length ``v`` turning by ``w`` from heading ``psi0``."""
    if abs(w) < 1e-12:
        return np.array([v * math.sin(psi0), v * math.cos(psi0)])
    r = v / w
    return np.array([r * (math.cos(psi0) - math.cos(psi0 + w)),
                     r * (math.sin(psi0 + w) - math.sin(psi0))])


def camera_poses(params: SceneParams) -> tuple[np.ndarray, np.ndarray]:
    """Camera positions and headings for frames ``-1 .. frames``.

    Parameters
    ----------
    params : SceneParams

    Returns
    -------
    positions : numpy.ndarray
        ``(frames + 2, 3)`` world ``(X, Y, Z)``; row ``k`` is frame ``k - 1``.
        Frame 0 is at ``(0, height_m, 0)``.
    headings : numpy.ndarray
        ``(frames + 2,)`` heading in radians (positive = turned right).
    """
    n = params.frames
    speeds = _motion_seq("speed", params.speed, n)
    yaws = _motion_seq("yaw", params.yaw, n)
    pos = np.zeros((n + 2, 3))
    psi = np.zeros(n + 2)
    pos[:, 1] = params.height_m
    # frame -1: the arc (speed[0], yaw[0]) ends at the origin with heading 0
    psi[0] = -yaws[0]
    pos[0, [0, 2]] = -_arc(psi[0], speeds[0], yaws[0])
    for t in range(n):                       # frame t -> t + 1
        k = t + 1
        psi[k + 1] = psi[k] + yaws[t]
        pos[k + 1, [0, 2]] = pos[k, [0, 2]] + _arc(psi[k], speeds[t], yaws[t])
    return pos, psi


def camera_rotation(heading: float, pitch: float) -> np.ndarray:
    """Rotation matrix whose columns are the camera's x, y, z axes in the world.

    Parameters
    ----------
    heading : float
        Vehicle heading, radians (positive = right).
    pitch : float
        Downward pitch, radians (positive = down).

    Returns
    -------
    numpy.ndarray
        ``(3, 3)``; ``world = R @ camera`` for directions.
    """
    right = np.array([math.cos(heading), 0.0, -math.sin(heading)])
    down = np.array([0.0, -1.0, 0.0])
    fwd = np.array([math.sin(heading), 0.0, math.cos(heading)])
    ey = math.cos(pitch) * down - math.sin(pitch) * fwd
    ez = math.sin(pitch) * down + math.cos(pitch) * fwd
    return np.stack([right, ey, ez], axis=1)


def _pose(params: SceneParams, t: int) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(t, numbers.Integral) or not -1 <= t <= params.frames:
        raise ValueError(f"frame must be an integer in -1..{params.frames}, not {t!r}")
    pos, psi = camera_poses(params)
    return pos[t + 1], camera_rotation(psi[t + 1], params.theta)


def project(params: SceneParams, t: int, points, w=1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Project world points into the camera of frame ``t``.

    Parameters
    ----------
    params : SceneParams
    t : int
        Frame, ``-1 .. frames``.
    points : array_like
        ``(..., 3)`` world ``(X, Y, Z)``.
    w : float or array_like
        Homogeneous weight: 1 for points, 0 for directions (points at
        infinity), broadcast against ``points[..., 0]``.

    Returns
    -------
    col, row, depth : numpy.ndarray
        Image coordinates (pixel centres at integers) and camera ``z``
        (positive in front of the camera).
    """
    c, r = _pose(params, t)
    p = np.asarray(points, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)[..., None]
    pc = (p - w * c) @ r                      # = R^T (P - w C), row vectors
    cx, cy = params.principal_point
    f = params.f
    z = pc[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        return cx + f * pc[..., 0] / z, cy + f * pc[..., 1] / z, z


def ground_plane_flow(x, y, f: float, h: float, pitch: float, speed: float,
                      yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """Instantaneous flow of floor points (the spec's small-motion model).

    Parameters
    ----------
    x, y : array_like
        Image coordinates relative to the principal point (x right, y down).
    f : float
        Focal length, pixels.
    h : float
        Camera height, metres.
    pitch : float
        Downward pitch, radians.
    speed : float
        Forward speed, metres per frame.
    yaw : float
        Yaw rate, radians per frame, positive = turning right.

    Returns
    -------
    u, v : numpy.ndarray
        With ``s = y cos(pitch) + f sin(pitch)``:
        ``v = speed s^2 / (f h) - (yaw / f) s x`` (spec, section 4) and
        ``u = speed cos(pitch) s x / (f h) - yaw (f cos(pitch) - y sin(pitch)
        + x^2 cos(pitch) / f)``.  Only meaningful below the horizon (``s > 0``).
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    c, sn = math.cos(pitch), math.sin(pitch)
    s = y * c + f * sn
    v = speed / (f * h) * s ** 2 - yaw / f * s * x
    u = speed * c / (f * h) * s * x - yaw * (f * c - y * sn + x ** 2 * c / f)
    return u, v


# --------------------------------------------------------------------------
# Ray casting
# --------------------------------------------------------------------------

def _ray_dirs(params: SceneParams, s: int, dtype) -> np.ndarray:
    """Camera-frame ray directions ``(x, y, f)`` of an ``s x s`` sub-sample grid.

    Shape ``(H*s, W*s, 3)``: sub-sample ``(a, b)`` of pixel ``(i, j)`` is at
    row ``i*s + a``, column ``j*s + b``.
    """
    cx, cy = params.principal_point
    off = (np.arange(s) + 0.5) / s - 0.5
    cols = (np.arange(params.width)[:, None] + off[None, :]).ravel() - cx
    rows = (np.arange(params.height)[:, None] + off[None, :]).ravel() - cy
    d = np.empty((rows.size, cols.size, 3), dtype=dtype)
    d[..., 0] = cols[None, :]
    d[..., 1] = rows[:, None]
    d[..., 2] = params.f
    return d


class _Hits(NamedTuple):
    t: np.ndarray        # ray parameter (inf = sky); point = origin + t * d
    label: np.ndarray    # int16 label
    axis: np.ndarray     # int8 axis of the surface normal (0 X, 1 Y, 2 Z)


def _box_rect(params, origin, rot, box, s):
    """Sub-sample rectangle (r0, r1, c0, c1) that holds the box, or None = all."""
    pc = (box.corners() - origin) @ rot
    if np.any(pc[:, 2] < 1e-3):
        return None
    cx, cy = params.principal_point
    col = cx + params.f * pc[:, 0] / pc[:, 2]
    row = cy + params.f * pc[:, 1] / pc[:, 2]
    c0 = int(math.floor((col.min() + 0.5) * s)) - 2
    c1 = int(math.ceil((col.max() + 0.5) * s)) + 2
    r0 = int(math.floor((row.min() + 0.5) * s)) - 2
    r1 = int(math.ceil((row.max() + 0.5) * s)) + 2
    c0, r0 = max(c0, 0), max(r0, 0)
    c1, r1 = min(c1, params.width * s), min(r1, params.height * s)
    return r0, r1, c0, c1


def _cast(params: SceneParams, origin: np.ndarray, rot: np.ndarray, d: np.ndarray,
          s: int) -> _Hits:
    """Cast world rays ``d`` (grid ``(R, C, 3)``) from ``origin``."""
    dt = d.dtype
    shape = d.shape[:2]
    tbest = np.full(shape, np.inf, dtype=dt)
    label = np.zeros(shape, dtype=np.int16)
    axis = np.zeros(shape, dtype=np.int8)
    tiny = np.asarray(1e-30, dtype=dt)
    # floor Y = 0
    dy = d[..., 1]
    hit = dy < 0
    with np.errstate(divide="ignore"):
        tf = np.where(hit, -origin[1] / np.where(hit, dy, -1), np.inf).astype(dt)
    tbest[hit] = tf[hit]
    label[hit] = LABEL_FLOOR
    axis[hit] = 1
    # backdrop wall Z = backdrop_m (a plane facing the vehicle)
    if params.backdrop_m is not None:
        dz = d[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            tw = (params.backdrop_m - origin[2]) / dz
        hit = (dz > 0) & (tw > 0) & (tw < tbest)
        hit &= origin[1] + tw * dy >= 0
        tbest[hit] = tw[hit]
        label[hit] = LABEL_WALL
        axis[hit] = 2
    # boxes (slab method), each only over the rectangle its corners project to
    for i, box in enumerate(params.boxes):
        rect = _box_rect(params, origin, rot, box, s) if s else None
        if rect is None:
            sl = (slice(None), slice(None))
        else:
            r0, r1, c0, c1 = rect
            if r0 >= r1 or c0 >= c1:
                continue
            sl = (slice(r0, r1), slice(c0, c1))
        dd = d[sl]
        tnear = np.full(dd.shape[:2], -np.inf, dtype=dt)
        tfar = np.full(dd.shape[:2], np.inf, dtype=dt)
        near_axis = np.zeros(dd.shape[:2], dtype=np.int8)
        lo, hi = box.lo, box.hi
        for a in range(3):
            da = dd[..., a]
            da = np.where(np.abs(da) < tiny, tiny, da)
            inv = 1 / da
            t1 = (lo[a] - origin[a]) * inv
            t2 = (hi[a] - origin[a]) * inv
            tn = np.minimum(t1, t2)
            tx = np.maximum(t1, t2)
            better = tn > tnear
            tnear = np.where(better, tn, tnear)
            near_axis = np.where(better, np.int8(a), near_axis)
            tfar = np.minimum(tfar, tx)
        tb = tbest[sl]
        hit = (tnear <= tfar) & (tnear > 0) & (tnear < tb)
        tb[hit] = tnear[hit]
        label[sl][hit] = LABEL_BOX0 + i
        axis[sl][hit] = near_axis[hit]
    return _Hits(tbest, label, axis)


class PixelGeometry(NamedTuple):
    """What the centre of each pixel sees at one frame (:func:`pixel_geometry`).

    Attributes
    ----------
    points : numpy.ndarray
        ``(H, W, 3)`` world point seen; for sky pixels the unit ray direction.
    is_point : numpy.ndarray
        ``(H, W)`` bool; False for sky (``points`` holds a direction).
    labels : numpy.ndarray
        ``(H, W)`` int16: ``LABEL_SKY``, ``LABEL_FLOOR``, ``LABEL_WALL``, or
        ``LABEL_BOX0 + i`` for box ``i``.
    depth : numpy.ndarray
        ``(H, W)`` camera ``z`` of the point (inf for sky).
    """

    points: np.ndarray
    is_point: np.ndarray
    labels: np.ndarray
    depth: np.ndarray


def pixel_geometry(params: SceneParams, t: int, cols=None, rows=None) -> PixelGeometry:
    """Ray cast the pixel centres (or given image points) of frame ``t``, float64.

    Parameters
    ----------
    params : SceneParams
    t : int
        Frame, ``-1 .. frames``.
    cols, rows : array_like, optional
        Image coordinates (pixel centres at integers) of the rays to cast,
        broadcast together; default: every pixel centre, shape ``(H, W)``.

    Returns
    -------
    PixelGeometry
        Arrays of the rays' shape.
    """
    origin, rot = _pose(params, t)
    if cols is None and rows is None:
        dc = _ray_dirs(params, 1, np.float64)
        rect_s = 1
    else:
        if cols is None or rows is None:
            raise ValueError("give both cols and rows, or neither")
        cols, rows = np.broadcast_arrays(np.asarray(cols, dtype=np.float64),
                                         np.asarray(rows, dtype=np.float64))
        cx, cy = params.principal_point
        dc = np.stack([cols - cx, rows - cy, np.full(cols.shape, params.f)], axis=-1)
        dc = dc.reshape(1, -1, 3)
        rect_s = 0                            # not a pixel grid: no box rectangles
    d = dc @ rot.T
    hits = _cast(params, origin, rot, d, rect_s)
    sky = hits.label == LABEL_SKY
    tt = np.where(sky, 0.0, hits.t)
    points = origin + tt[..., None] * d
    unit = d / np.linalg.norm(d, axis=-1, keepdims=True)
    points[sky] = unit[sky]
    depth = np.where(sky, np.inf, tt * params.f)   # camera z = t * f (d_c = (x, y, f))
    g = PixelGeometry(points, ~sky, hits.label, depth)
    if rect_s == 0:
        shape = cols.shape
        g = PixelGeometry(points.reshape(shape + (3,)), (~sky).reshape(shape),
                          hits.label.reshape(shape), depth.reshape(shape))
    return g


def motion_field(params: SceneParams, t: int) -> tuple[np.ndarray, np.ndarray]:
    """Exact flow and obstacle mask of frame ``t`` (central difference).

    Parameters
    ----------
    params : SceneParams
    t : int
        Frame, ``0 .. frames - 1``.

    Returns
    -------
    flow : numpy.ndarray
        ``(H, W, 2)`` float32 ``(u, v)``, pixels per frame:
        ``(proj_{t+1}(P) - proj_{t-1}(P)) / 2`` for the world point ``P`` the
        pixel centre sees at frame ``t``.
    mask : numpy.ndarray
        ``(H, W)`` bool: the pixel centre sees a box.
    """
    if not isinstance(t, numbers.Integral) or not 0 <= t < params.frames:
        raise ValueError(f"frame must be an integer in 0..{params.frames - 1}, not {t!r}")
    g = pixel_geometry(params, t)
    w = g.is_point.astype(np.float64)
    c1, r1, _ = project(params, t + 1, g.points, w)
    c0, r0, _ = project(params, t - 1, g.points, w)
    flow = np.stack([(c1 - c0) / 2, (r1 - r0) / 2], axis=-1).astype(np.float32)
    return flow, g.labels >= LABEL_BOX0


# --------------------------------------------------------------------------
# Texture
# --------------------------------------------------------------------------

def _band_tile(rng: np.random.Generator) -> np.ndarray:
    """A periodic ``_TILE``-square band-pass noise tile, unit std, float32.

    Its spectrum is a one-octave-wide (half-power) raised-cosine ring in
    log-frequency around ``_TILE_KC`` cycles per tile, so that octaves spaced
    by a factor of 2 sum to a flat (pink) spectrum.  The shortest wavelength
    is ``_TILE / (2 * _TILE_KC)`` = 10.7 texels: bilinear interpolation is smooth.
    """
    n = _TILE
    noise = rng.standard_normal((n, n))
    k = np.fft.fftfreq(n) * n
    kk = np.hypot(k[:, None], k[None, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        lg = np.log2(kk / _TILE_KC)
        win = np.where(np.abs(lg) < 1, np.cos(np.pi / 2 * lg) ** 2, 0.0)
    tile = np.real(np.fft.ifft2(np.fft.fft2(noise) * win))
    tile /= tile.std()
    return tile.astype(np.float32)


def _remap(tile: np.ndarray, tu: np.ndarray, tv: np.ndarray) -> np.ndarray:
    """Bilinear periodic lookup of ``tile`` at 1-D texel coordinates."""
    m = tu.size
    cols = 1024
    rows = -(-m // cols)
    pad = rows * cols - m
    if pad:
        tu = np.concatenate([tu, np.zeros(pad, np.float32)])
        tv = np.concatenate([tv, np.zeros(pad, np.float32)])
    out = cv2.remap(tile, tu.reshape(rows, cols), tv.reshape(rows, cols),
                    cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
    return out.ravel()[:m]


class _Texture:
    """Sum of band-pass noise octaves, anisotropically filtered (anti-aliasing)."""

    def __init__(self, rng: np.random.Generator, tiles, lambda0: float, octaves: int):
        self.tiles = tiles
        self.lambdas = lambda0 * 2.0 ** np.arange(octaves)
        self.tile_idx = rng.integers(0, len(tiles), octaves)
        ang = rng.uniform(0, 2 * np.pi, octaves)
        self.cos, self.sin = np.cos(ang), np.sin(ang)
        self.off = rng.uniform(0, _TILE, (octaves, 2))
        self.norm = 1 / math.sqrt(octaves)

    def _lookup(self, k: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        scale = _TILE / _TILE_KC / self.lambdas[k]          # texels per metre
        c = np.float32(self.cos[k] * scale)
        s = np.float32(self.sin[k] * scale)
        tu = c * a - s * b + np.float32(self.off[k, 0])
        tv = s * a + c * b + np.float32(self.off[k, 1])
        tu -= np.floor(tu * np.float32(1 / _TILE)) * np.float32(_TILE)
        tv -= np.floor(tv * np.float32(1 / _TILE)) * np.float32(_TILE)
        return _remap(self.tiles[self.tile_idx[k]], tu, tv)

    def sample(self, a: np.ndarray, b: np.ndarray, ja: np.ndarray, jb: np.ndarray,
               ka: np.ndarray, kb: np.ndarray) -> np.ndarray:
        """Zero-mean texture (std about 1 with all octaves) at surface coords ``(a, b)``.

        ``(ja, jb)`` and ``(ka, kb)`` are the two sides of a sub-sample's
        footprint on the surface (the image Jacobian divided by the
        supersampling factor), metres.  Like a GPU's anisotropic filter,
        octave ``k`` (nominal wavelength ``L``) is averaged over ``n`` taps
        (``n`` in 1, 2, 4, 8, as few as needed) spread along the longer side
        ``F``; with the remaining footprint ``e = max(|shorter side|, |F| / n)``
        it has weight 1 where ``L >= 8 e``, 0 where ``L <= 4 e`` (its shortest
        wavelength ``L/2`` is then at the Nyquist limit of the taps), and a
        smoothstep in ``log2(L / e)`` between.
        """
        f32 = np.float32
        out = np.zeros(a.shape, dtype=f32)
        l1 = np.hypot(ja, jb)
        l2 = np.hypot(ka, kb)
        first = l1 >= l2
        long_ = np.where(first, l1, l2)
        short = np.where(first, l2, l1)
        da = np.where(first, ja, ka)
        db = np.where(first, jb, kb)
        log_long = np.log2(np.maximum(long_, f32(1e-12)))
        log_short = np.log2(np.maximum(short, f32(1e-12)))
        for k, lam in enumerate(self.lambdas):
            ll = f32(math.log2(lam))
            # taps needed for the long side to reach lam / 8: 2**ceil(log2(8 long / lam))
            ntap = np.clip(np.ceil(log_long + 3 - ll), 0, _MAX_TAPS_LOG2).astype(np.int8)
            loge = np.maximum(log_short, log_long - ntap)
            x = np.clip(ll - loge - 2, 0, 1)
            sel = x > 0
            if not sel.any():
                continue
            idx = np.nonzero(sel)[0]
            xs = x[idx]
            wgt = xs * xs * (3 - 2 * xs)
            nt = ntap[idx]
            val = np.empty(idx.size, dtype=f32)
            for m in range(_MAX_TAPS_LOG2 + 1):
                grp = nt == m
                if not grp.any():
                    continue
                gi = idx[grp]
                n = 1 << m
                if n == 1:
                    val[grp] = self._lookup(k, a[gi], b[gi])
                    continue
                aa, bb, pa, pb = a[gi], b[gi], da[gi], db[gi]
                acc = np.zeros(gi.size, dtype=f32)
                for j in range(n):
                    o = f32((j + 0.5) / n - 0.5)
                    acc += self._lookup(k, aa + o * pa, bb + o * pb)
                val[grp] = acc * f32(1 / n)
            out[idx] += val * wgt
        return out * f32(self.norm)


#: Floor texture layers other than the default: ``((shortest wavelength m,
#: octaves) or "pink", contrast, stretch along X, stretch along Z)``; a
#: stretch ``k`` makes the layer vary ``k`` times slower along that axis.
_FLOOR_LAYERS = {
    "fine": (((0.004, 7), 40.0, 1.0, 1.0),),
    "coarse": (((0.06, 8), 40.0, 1.0, 1.0),),
    "low_contrast": (("pink", 12.0, 1.0, 1.0),),
    "grass": (((0.006, 9), 34.0, 1.0, 5.0), ((0.1, 6), 12.0, 1.0, 1.0)),
    "tarmac": (((0.003, 5), 22.0, 1.0, 1.0), ((0.02, 4), 10.0, 3.0, 1.0),
               ((0.08, 7), 14.0, 1.0, 1.0)),
}
_FAR_OCTAVES = (0.05, 10)    # the background at infinity, on a cylinder of radius:
_FAR_RADIUS_M = 30.0


class _Textures:
    def __init__(self, params: SceneParams):
        rng = np.random.default_rng([params.seed, 0x5CE4E])
        self.tiles = [_band_tile(rng) for _ in range(_N_TILES)]
        self.floor = _Texture(rng, self.tiles, *_FLOOR_OCTAVES)
        self.wall = _Texture(rng, self.tiles, *_WALL_OCTAVES)
        self.boxes = []
        for _ in params.boxes:
            tex = _Texture(rng, self.tiles, *_BOX_OCTAVES)
            mean = float(rng.choice([rng.uniform(60, 105), rng.uniform(155, 195)]))
            self.boxes.append((tex, mean))
        # Textures added later draw from their own stream: the ones above stay as they were.
        extra = np.random.default_rng([params.seed, 0xF1002])
        self.floor_layers = [(self.floor, _FLOOR_CONTRAST, 1.0, 1.0)]
        if params.floor_texture != "pink":
            self.floor_layers = [
                (self.floor if octaves == "pink" else _Texture(extra, self.tiles, *octaves),
                 contrast, sa, sb)
                for octaves, contrast, sa, sb in _FLOOR_LAYERS[params.floor_texture]]
        self.far = _Texture(extra, self.tiles, *_FAR_OCTAVES)


_TEXTURE_CACHE: dict = {}


def _textures(params: SceneParams) -> _Textures:
    key = (params.seed, len(params.boxes), params.floor_texture)
    tex = _TEXTURE_CACHE.get(key)
    if tex is None:
        if len(_TEXTURE_CACHE) > 8:
            _TEXTURE_CACHE.clear()
        tex = _TEXTURE_CACHE[key] = _Textures(params)
    return tex


# --------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------

def _far_coords(d: np.ndarray, sel: np.ndarray):
    """Surface coordinates of the background at infinity for the world rays ``d``
    (the sub-sample grid ``(R, C, 3)``): azimuth and the tangent of the elevation
    on a cylinder of radius :data:`_FAR_RADIUS_M` that travels with the camera
    (so only rotation moves it), and the footprint of each sub-sample (the
    differences to the grid's neighbours); only where ``sel``."""
    r = np.float32(_FAR_RADIUS_M)
    horiz = np.hypot(d[..., 0], d[..., 2])
    a = r * np.arctan2(d[..., 0], d[..., 2])
    b = r * d[..., 1] / np.maximum(horiz, np.float32(1e-6))
    ja, jb = np.gradient(a, axis=1), np.gradient(b, axis=1)
    ka, kb = np.gradient(a, axis=0), np.gradient(b, axis=0)
    return tuple(x[sel].astype(np.float32) for x in (a, b, ja, jb, ka, kb))


def render_image(params: SceneParams, t: int) -> np.ndarray:
    """Render frame ``t`` as an 8-bit grey image.

    Parameters
    ----------
    params : SceneParams
    t : int
        Frame, ``0 .. frames - 1``.

    Returns
    -------
    numpy.ndarray
        ``(H, W)`` uint8: the average of ``supersample**2`` ray-cast
        sub-samples per pixel, rounded, plus optional sensor noise.
    """
    if not isinstance(t, numbers.Integral) or not 0 <= t < params.frames:
        raise ValueError(f"frame must be an integer in 0..{params.frames - 1}, not {t!r}")
    s = params.supersample
    origin, rot = _pose(params, t)
    dt = np.float32
    d = _ray_dirs(params, s, dt) @ rot.T.astype(dt)
    hits = _cast(params, origin.astype(dt), rot, d, s)
    tex = _textures(params)
    grey = np.full(hits.t.shape, SKY_GREY, dtype=np.float32)
    tt = hits.t
    o32 = origin.astype(dt)
    ex, ey = rot[:, 0].astype(dt), rot[:, 1].astype(dt)   # d(ray)/d(col), d(ray)/d(row)

    def surface(sel, ca, cb):
        """Hit points, axes and footprint sides in surface coords (ca, cb)."""
        ts = tt[sel]
        ds = d[sel]
        p = o32 + ts[:, None] * ds
        ax = hits.axis[sel].astype(np.intp)
        dn = np.take_along_axis(ds, ax[:, None], axis=1)[:, 0]
        dn = np.where(np.abs(dn) < 1e-12, np.float32(1e-12), dn)
        # Jacobian of the hit point: t * (e - (n.e / n.d) d), per sub-sample
        jx = (ts / s)[:, None] * (ex - (ex[ax] / dn)[:, None] * ds)
        jy = (ts / s)[:, None] * (ey - (ey[ax] / dn)[:, None] * ds)
        take = lambda v, c: v[:, c] if np.isscalar(c) else np.take_along_axis(  # noqa: E731
            v, c[:, None], axis=1)[:, 0]
        return (p, ax, take(p, ca), take(p, cb), take(jx, ca), take(jx, cb),
                take(jy, ca), take(jy, cb))

    sel = hits.label == LABEL_FLOOR
    if sel.any():
        _, _, a, b, ja, jb, ka, kb = surface(sel, 0, 2)
        value = np.zeros(a.shape, np.float32)
        for layer, contrast, sa, sb in tex.floor_layers:
            ia, ib = dt(1 / sa), dt(1 / sb)
            value += contrast * layer.sample(a * ia, b * ib, ja * ia, jb * ib, ka * ia, kb * ib)
        grey[sel] = SKY_GREY + value
    sel = hits.label == LABEL_SKY
    if params.background == "far" and sel.any():
        grey[sel] = SKY_GREY + _FLOOR_CONTRAST * tex.far.sample(*_far_coords(d, sel))
    sel = hits.label == LABEL_WALL
    if sel.any():
        _, _, *coords = surface(sel, 0, 1)
        grey[sel] = SKY_GREY + _FLOOR_CONTRAST * tex.wall.sample(*coords)
    for i, (btex, mean) in enumerate(tex.boxes):
        sel = hits.label == LABEL_BOX0 + i
        if not sel.any():
            continue
        # surface coordinates: X faces (Z, Y), Y (top) (X, Z), Z faces (X, Y)
        ax = hits.axis[sel].astype(np.intp)
        ca = np.where(ax == 0, 2, 0)
        cb = np.where(ax == 1, 2, 1)
        _, _, *coords = surface(sel, ca, cb)
        shade = np.choose(ax, [_FACE_SHADE[0], _FACE_SHADE[1], _FACE_SHADE[2]]).astype(dt)
        grey[sel] = shade * (mean + _BOX_CONTRAST * btex.sample(*coords))
    h, w = params.height, params.width
    img = grey.reshape(h, s, w, s).mean(axis=(1, 3))
    if params.gain_flicker > 0:
        gain = 1 + params.gain_flicker * np.random.default_rng([params.seed, 0x6A1, t]).normal()
        img = img * gain
    if params.noise_std > 0:
        rng = np.random.default_rng([params.seed, 0x401CE, t])
        img = img + rng.normal(0, params.noise_std, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def render_frame(params: SceneParams, t: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Render frame ``t`` with its exact flow and obstacle mask.

    Parameters
    ----------
    params : SceneParams
    t : int
        Frame, ``0 .. frames - 1``.

    Returns
    -------
    image : numpy.ndarray
        ``(H, W)`` uint8.
    flow : numpy.ndarray
        ``(H, W, 2)`` float32 ``(u, v)`` (see :func:`motion_field`).
    mask : numpy.ndarray
        ``(H, W)`` bool, True where the pixel centre sees an obstacle.
    """
    flow, mask = motion_field(params, t)
    return render_image(params, t), flow, mask


def iter_scene(params: SceneParams) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Yield :func:`render_frame` for frames ``0 .. frames - 1``."""
    for t in range(params.frames):
        yield render_frame(params, t)


def render_scene(params: SceneParams) -> tuple[list[np.ndarray], list[np.ndarray],
                                                 list[np.ndarray]]:
    """Render every frame of a scene.

    Parameters
    ----------
    params : SceneParams

    Returns
    -------
    frames : list of numpy.ndarray
        ``(H, W)`` uint8 images.
    flows : list of numpy.ndarray
        ``(H, W, 2)`` float32 exact flow (central difference, pixels/frame).
    masks : list of numpy.ndarray
        ``(H, W)`` bool obstacle masks.
    """
    frames, flows, masks = [], [], []
    for img, flow, mask in iter_scene(params):
        frames.append(img)
        flows.append(flow)
        masks.append(mask)
    return frames, flows, masks


def camera_info(params: SceneParams) -> dict:
    """The ``camera.json`` content of a scene.

    Parameters
    ----------
    params : SceneParams

    Returns
    -------
    dict
        ``focal_px``, ``cx``, ``cy``, ``height_m``, ``pitch_deg`` (positive =
        down), ``speed_m_per_frame`` and ``yaw_rad_per_frame`` (positive =
        right; a number, or a list of one value per frame, value ``t`` being
        the motion from frame ``t`` to ``t+1``), ``width``, ``height``,
        ``frames``, ``obstacles`` (list of ``{x_m, z_m, width_m, depth_m,
        height_m}``), and descriptive extras (conventions, poses, seed).
    """
    cx, cy = params.principal_point
    pos, psi = camera_poses(params)
    seq = lambda v: v if _is_number(v) else list(v)  # noqa: E731
    return {
        "focal_px": params.f,
        "cx": cx,
        "cy": cy,
        "height_m": params.height_m,
        "pitch_deg": params.pitch_deg,
        "speed_m_per_frame": seq(params.speed),
        "yaw_rad_per_frame": seq(params.yaw),
        "width": params.width,
        "height": params.height,
        "frames": params.frames,
        "obstacles": [{"x_m": b.x, "z_m": b.z, "width_m": b.width, "depth_m": b.depth,
                       "height_m": b.height} for b in params.boxes],
        "hfov_deg": math.degrees(2 * math.atan(params.width / 2 / params.f)),
        "seed": params.seed,
        "supersample": params.supersample,
        "noise_std": params.noise_std,
        "gain_flicker": params.gain_flicker,
        "floor_texture": params.floor_texture,
        "background": params.background,
        "above_horizon": (f"textured wall at world Z = {params.backdrop_m} m (not floor)"
                          if params.backdrop_m is not None else
                          "uniform grey sky (128) at infinity" if params.background == "sky"
                          else "textured background at infinity (rotation-only flow)"),
        "conventions": {
            "world": "X right, Y up, Z forward at frame 0; floor Y = 0; metres",
            "camera": "x right, y down; pitch positive = looking down; pixel centres at "
                      "integer coordinates (column, row); cx, cy in those coordinates",
            "yaw": "positive = turning right (heading from +Z towards +X)",
            "motion": "value t of speed/yaw is the arc driven from frame t to t+1",
            "flow": "(u, v) pixels/frame, u right, v down; central difference "
                    "(proj_{t+1}(P) - proj_{t-1}(P)) / 2 of the world point P seen "
                    "by the pixel centre at frame t",
            "mask": "255 where the pixel centre sees an obstacle box",
        },
        "poses": [{"frame": k - 1, "x_m": float(pos[k, 0]), "z_m": float(pos[k, 2]),
                   "heading_rad": float(psi[k])} for k in range(1, params.frames + 1)],
    }


def write_scene(out_dir: str | os.PathLike, params: SceneParams, *,
                progress: Callable[[Iterable, int], Iterable] | None = None) -> Path:
    """Render a scene and write it to a directory.

    Writes ``frameNNNN.png`` (8-bit grey, ``NNNN`` from ``0000``),
    ``flow/frameNNNN.flo`` (Middlebury, via :func:`ridgeflow.golden.io.flo.write_flo`),
    ``masks/frameNNNN.png`` (255 = obstacle, 0 = not) and ``camera.json``
    (:func:`camera_info`).

    Parameters
    ----------
    out_dir : str or os.PathLike
        Destination directory (created if missing).
    params : SceneParams
    progress : callable, optional
        ``progress(iterable, total)`` wraps the iterator over frames (for a
        progress bar such as ``tqdm``).

    Returns
    -------
    pathlib.Path
        ``out_dir``.
    """
    from ridgeflow.golden.io.flo import write_flo
    from ridgeflow.golden.io.images import save_grey_png

    out = Path(out_dir)
    (out / "flow").mkdir(parents=True, exist_ok=True)
    (out / "masks").mkdir(parents=True, exist_ok=True)
    from ridgeflow.golden.io.atomic import write_atomic
    write_atomic(out / "camera.json", json.dumps(camera_info(params), indent=2) + "\n")
    frames: Iterable = enumerate(iter_scene(params))
    if progress is not None:
        frames = progress(frames, params.frames)
    for t, (img, flow, mask) in frames:
        name = f"frame{t:04d}"
        save_grey_png(out / f"{name}.png", img)
        write_flo(out / "flow" / f"{name}.flo", flow)
        save_grey_png(out / "masks" / f"{name}.png", np.where(mask, 255, 0).astype(np.uint8))
    return out


# --------------------------------------------------------------------------
# Ready-made scenes
# --------------------------------------------------------------------------

def _boxes(*specs) -> tuple[Box, ...]:
    return tuple(Box(*s) for s in specs)


#: Ready-made scenes at 320x240 (focal length from a 60-degree horizontal
#: field of view, so any size gives the same view; f = 277.1 px at 320 wide):
#: camera 0.45 m high pitched down 12 degrees (horizon at row 60 of 240),
#: 0.012 m/frame (0.36 m/s at 30 frames/s), 20 frames.  At 320x240 the floor
#: flow peaks at the bottom row: v = 2.93 px/frame, |flow| = 3.9 px/frame in the
#: bottom corners when driving straight; turning (yaw -+0.006 rad/frame) adds
#: about 1.6 px/frame of u, up to |v| = 3.5 and |flow| = 5.8 in the corners.
#: Box tuples are ``(x, z, width, depth, height)`` in metres:
#:
#: ``straight``       four boxes 0.3-0.6 m tall at 1.8, 3, 4.5 and 6 m
#: ``turn_left``      yaw -0.006 rad/frame, three boxes at 2-3.5 m, two on the left
#: ``turn_right``     the mirror image, yaw +0.006 rad/frame
#: ``near_obstacle``  one 0.25 m box, front face 1.05 m ahead (0.82 m at the last frame)
#: ``far_obstacle``   one 0.5 m box 6 m ahead
#: ``no_obstacle``    floor only
#: ``tall_obstacle``  a 0.8 m box (taller than the camera) 3.5 m ahead, visible
#:                    above the horizon
SCENES: dict[str, SceneParams] = {
    "straight": SceneParams(boxes=_boxes((-0.6, 1.8, 0.3, 0.3, 0.3),
                                         (0.4, 3.0, 0.4, 0.3, 0.4),
                                         (-0.2, 4.5, 0.5, 0.4, 0.5),
                                         (1.2, 6.0, 0.6, 0.4, 0.6))),
    "turn_left": SceneParams(yaw=-0.006,
                             boxes=_boxes((-0.9, 2.0, 0.3, 0.3, 0.3),
                                          (-1.6, 3.5, 0.4, 0.4, 0.4),
                                          (0.3, 2.8, 0.3, 0.3, 0.3))),
    "turn_right": SceneParams(yaw=0.006,
                              boxes=_boxes((0.9, 2.0, 0.3, 0.3, 0.3),
                                           (1.6, 3.5, 0.4, 0.4, 0.4),
                                           (-0.3, 2.8, 0.3, 0.3, 0.3))),
    "near_obstacle": SceneParams(boxes=_boxes((0.05, 1.2, 0.4, 0.3, 0.25))),
    "far_obstacle": SceneParams(boxes=_boxes((-0.1, 6.0, 0.6, 0.4, 0.5))),
    "no_obstacle": SceneParams(),
    "tall_obstacle": SceneParams(boxes=_boxes((0.2, 3.5, 0.5, 0.4, 0.8))),
}


def scene_names() -> list[str]:
    """Names of the ready-made scenes, in :data:`SCENES` order."""
    return list(SCENES)


def scene_params(name: str, *, width: int = 320, height: int = 240, **overrides) -> SceneParams:
    """A ready-made scene at a given image size.

    Parameters
    ----------
    name : str
        Key of :data:`SCENES`.
    width, height : int
        Image size; the focal length follows the width (same field of view),
        and the principal point is the image centre.
    **overrides
        Other :class:`SceneParams` fields to change (``frames``, ``seed``,
        ``supersample``, ...).

    Returns
    -------
    SceneParams

    Raises
    ------
    ValueError
        If ``name`` is not a ready-made scene, or a field is invalid.
    """
    if name not in SCENES:
        raise ValueError(f"unknown scene {name!r}; choose from {', '.join(SCENES)}")
    return dataclasses.replace(SCENES[name], width=width, height=height, **overrides)


def default_camera(width: int, height: int):
    """The camera of the ready-made scenes (``straight``) at a frame size, as the
    obstacle model's :class:`~ridgeflow.golden.obstacle.model.Camera`: what the
    toolchain drivers give the hardware when no ``camera.json`` is named."""
    from ridgeflow.golden.obstacle.model import Camera
    return Camera.from_dict(camera_info(scene_params("straight", width=width, height=height)))
