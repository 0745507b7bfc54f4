"""Scene families: synthetic ground-vehicle scenes drawn from parameter ranges with a seed.

A :class:`SceneFamily` holds ranges (camera height, pitch, field of view,
speed, yaw, obstacles, floor textures, background, camera noise, gain
flicker); :func:`draw_scene` turns a family and a seed into the
:class:`~ridgeflow.golden.obstacle.scene.SceneParams` of one scene,
deterministically (the same family and seed give the same scene on every
machine).  :data:`FAMILIES` are the families the obstacle detector is
designed and measured on, and :data:`SEED_SETS` the two fixed seed sets:

``tuning``
    seeds 0, 1, ... (``seeds`` of the family: 24 for ``reference``, the
    family closest to the reference scenes of the specification, 8 for the others):
    every design choice of the detector is measured on these scenes only;
``held-out``
    seeds 1000, 1001, ... (as many): the figures that are reported, never
    looked at while designing.

A drawn scene has :data:`SCENE_FRAMES` (22) frames: the flow cores need 7
frames for one flow field (``frames_needed`` of ``paper`` and ``improved``),
so a scene gives 16 flow fields, and an obstacle's track (one box over its
sequence) is scored over up to 16 frames.

Ranges (uniform unless a line says otherwise; ``h`` = camera height):

* speed: from a drawn floor flow at the bottom row's centre when driving
  straight (``v_bottom`` px/frame; ``V = v_bottom f h / s_bottom^2``), so that
  every geometry gives flows of the size a flow core sees, or (``reference``)
  drawn directly in m/frame;
* yaw: constant per scene, or (``yaw_drift``) drifting linearly over the
  scene from the drawn value to another one;
* obstacles: boxes of drawn width, depth and height standing on the floor,
  their front ``distance`` metres ahead of the camera's start and placed
  sideways within 80 % of the half field of view; kerbs (``kerb_probability``
  per scene): a long low box across the way or along one side; footprints
  never overlap and leave the camera's path free.

See :data:`FAMILIES` for each family's ranges.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field

import numpy as np

from ridgeflow.golden.obstacle.scene import BACKGROUNDS, FLOOR_TEXTURES, Box, SceneParams

__all__ = ["SceneFamily", "FAMILIES", "SEED_SETS", "SCENE_FRAMES", "draw_scene", "family_names",
           "seed_set", "scene_name", "parse_scene_name"]

Range = tuple[float, float]

#: Frames of a drawn scene: 16 flow fields of a flow core that needs 7 frames for one.
SCENE_FRAMES = 22


@dataclass(frozen=True)
class SceneFamily:
    """Parameter ranges of one family (see the module docstring).

    Lengths in metres, angles in degrees, yaw in rad/frame, flows in
    px/frame, noise in grey levels, flicker as a fraction of the gain.
    The obstacles' sizes and ``distance`` are in metres, or, when
    ``relative_to_height`` is set, in multiples of the camera height (and
    kerbs scale with ``h / 0.4 m``).  ``flicker_with_noise``: flicker only in
    the scenes that have camera noise.
    """

    name: str
    doc: str
    height_m: Range = (0.4, 0.4)
    pitch_deg: Range = (18.0, 18.0)
    hfov_deg: Range = (56.0, 56.0)
    v_bottom_px: Range | None = (1.5, 4.0)
    speed_m: Range | None = None
    yaw_max: float = 0.006
    yaw_drift: float = 0.0
    obstacles: tuple[int, int] = (1, 3)
    obstacle_width: Range = (0.25, 0.9)
    obstacle_depth: Range = (0.2, 0.6)
    obstacle_height: Range = (0.12, 0.7)
    distance: Range = (1.3, 3.0)
    relative_to_height: bool = False
    kerb_probability: float = 0.0
    textures: tuple[str, ...] = ("pink",)
    backgrounds: tuple[str, ...] = ("sky", "far")
    wall_probability: float = 0.0
    wall_distance: Range = (150.0, 400.0)
    noise_probability: float = 0.0
    noise_std: Range = (0.0, 0.0)
    flicker_probability: float = 0.0
    gain_flicker: Range = (0.0, 0.0)
    flicker_with_noise: bool = False
    seeds: int = 8
    frames: int = SCENE_FRAMES
    supersample: int = 2
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        for t in self.textures:
            if t not in FLOOR_TEXTURES:
                raise ValueError(f"family {self.name}: unknown floor texture {t!r}")
        for b in self.backgrounds:
            if b not in BACKGROUNDS:
                raise ValueError(f"family {self.name}: unknown background {b!r}")
        if (self.v_bottom_px is None) == (self.speed_m is None):
            raise ValueError(f"family {self.name}: give exactly one of v_bottom_px and speed_m")


#: The families (names in the order the benchmark reports them).
FAMILIES: dict[str, SceneFamily] = {f.name: f for f in (
    SceneFamily(
        "reference", "the independent scenes of issue 14: camera 0.4 m (0.35-0.45) "
        "pitched 16-20 deg, f = 300 px (290-310), 0.008-0.015 m/frame, yaw up to "
        "+-0.006, 1-3 boxes 0.25-0.9 m wide and 0.12-0.7 m high at 1.3-3 m, a kerb in "
        "half of them, camera noise 1.5-2 grey levels with 1 % gain flicker in 40 %",
        height_m=(0.35, 0.45), pitch_deg=(16.0, 20.0), hfov_deg=(54.6, 57.8),
        v_bottom_px=None, speed_m=(0.008, 0.015), yaw_max=0.006, obstacles=(1, 3),
        kerb_probability=0.5, noise_probability=0.4, noise_std=(1.5, 2.0),
        flicker_probability=1.0, gain_flicker=(0.01, 0.01), flicker_with_noise=True,
        seeds=24),
    SceneFamily(
        "geometry", "wide camera ranges: height 0.2-1.0 m, pitch 5-25 deg, field of "
        "view 45-75 deg, bottom-row flow 1-5 px/frame, yaw up to +-0.01 with drift, "
        "0-4 boxes sized and placed relative to the camera height",
        height_m=(0.2, 1.0), pitch_deg=(5.0, 25.0), hfov_deg=(45.0, 75.0),
        v_bottom_px=(1.0, 5.0), yaw_max=0.01, yaw_drift=0.004, obstacles=(0, 4),
        obstacle_width=(0.6, 2.2), obstacle_depth=(0.5, 1.5), obstacle_height=(0.3, 2.0),
        distance=(3.0, 9.0), relative_to_height=True, kerb_probability=0.2),
    SceneFamily(
        "texture", "floors other than the pink noise: fine, coarse, low contrast, grass "
        "(streaks along the way), tarmac; camera 0.3-0.6 m, pitch 10-22 deg, field of "
        "view 50-65 deg",
        height_m=(0.3, 0.6), pitch_deg=(10.0, 22.0), hfov_deg=(50.0, 65.0),
        v_bottom_px=(1.5, 5.0), obstacles=(1, 3), distance=(1.3, 3.5),
        obstacle_height=(0.15, 0.9), kerb_probability=0.3,
        textures=("fine", "coarse", "low_contrast", "grass", "tarmac")),
    SceneFamily(
        "noise", "camera noise 0.5-3 grey levels and gain flicker 0.5-2 % in every "
        "scene, any texture; camera 0.3-0.6 m, pitch 10-22 deg",
        height_m=(0.3, 0.6), pitch_deg=(10.0, 22.0), hfov_deg=(50.0, 65.0),
        v_bottom_px=(1.5, 5.0), obstacles=(1, 3), distance=(1.3, 3.5),
        obstacle_height=(0.15, 0.9), kerb_probability=0.3, textures=FLOOR_TEXTURES,
        noise_probability=1.0, noise_std=(0.5, 3.0),
        flicker_probability=1.0, gain_flicker=(0.005, 0.02)),
    SceneFamily(
        "clutter", "2-4 obstacles, tall ones reaching above the horizon (up to 2.5 h), "
        "kerbs in 70 %, a textured background at infinity, in 40 % a far wall (150-400 m for a 0.4 m camera) in front of it",
        height_m=(0.3, 0.6), pitch_deg=(8.0, 22.0), hfov_deg=(50.0, 70.0),
        v_bottom_px=(1.5, 5.0), yaw_max=0.008, obstacles=(2, 4),
        obstacle_width=(0.5, 2.2), obstacle_height=(0.4, 2.5), distance=(3.0, 9.0),
        relative_to_height=True, kerb_probability=0.7, textures=FLOOR_TEXTURES,
        backgrounds=("far",), wall_probability=0.4,
        noise_probability=0.3, noise_std=(0.5, 2.0),
        flicker_probability=0.3, gain_flicker=(0.005, 0.01)),
    SceneFamily(
        "empty", "no obstacles (the floor's false positives alone): wide camera "
        "ranges, any texture and background, noise and flicker in half of them",
        height_m=(0.2, 1.0), pitch_deg=(5.0, 25.0), hfov_deg=(45.0, 75.0),
        v_bottom_px=(1.0, 5.0), yaw_max=0.01, yaw_drift=0.004, obstacles=(0, 0),
        textures=FLOOR_TEXTURES, wall_probability=0.2,
        noise_probability=0.5, noise_std=(0.5, 3.0),
        flicker_probability=0.5, gain_flicker=(0.005, 0.02)),
)}

#: The two fixed seed sets: their first seeds (a family takes ``seeds`` from there).
SEED_SETS: dict[str, int] = {"tuning": 0, "held-out": 1000}


def family_names() -> list[str]:
    return list(FAMILIES)


def seed_set(name: str, family: str | None = None) -> tuple[int, ...]:
    """The seeds of a set (``"tuning"`` or ``"held-out"``) for a family (default:
    as many as the family with the most)."""
    if name not in SEED_SETS:
        raise ValueError(f"unknown seed set {name!r}; choose from {', '.join(SEED_SETS)}")
    if family is not None and family not in FAMILIES:
        raise ValueError(f"unknown scene family {family!r}; choose from {', '.join(FAMILIES)}")
    n = FAMILIES[family].seeds if family is not None else max(f.seeds for f in FAMILIES.values())
    return tuple(range(SEED_SETS[name], SEED_SETS[name] + n))


def scene_name(family: str, seed: int) -> str:
    """The directory name of a drawn scene: ``<family>-<seed>`` (seed 4 digits)."""
    return f"{family}-{seed:04d}"


def parse_scene_name(name: str) -> tuple[str, int] | None:
    """``(family, seed)`` of a :func:`scene_name`, or None."""
    fam, _, seed = name.rpartition("-")
    if fam in FAMILIES and seed.isdigit():
        return fam, int(seed)
    return None


def _u(rng, r: Range) -> float:
    lo, hi = r
    return float(lo) if hi <= lo else float(rng.uniform(lo, hi))


def _overlaps(box: Box, boxes, margin=0.1) -> bool:
    for b in boxes:
        if (abs(box.x - b.x) < (box.width + b.width) / 2 + margin
                and abs(box.z - b.z) < (box.depth + b.depth) / 2 + margin):
            return True
    return False


def _kerb(rng, fam: SceneFamily, h: float) -> Box:
    """A long low box across the way or along one side."""
    scale = h / 0.4 if fam.relative_to_height else 1.0
    height = _u(rng, (0.08, 0.25)) * scale
    if rng.random() < 0.5:                                  # across
        front = _u(rng, fam.distance) * (h if fam.relative_to_height else 1.0)
        depth = _u(rng, (0.15, 0.3)) * scale
        return Box(_u(rng, (-0.6, 0.6)) * scale, front + depth / 2,
                   _u(rng, (1.5, 4.0)) * scale, depth, height)
    side = 1 if rng.random() < 0.5 else -1                  # along one side
    width = _u(rng, (0.15, 0.3)) * scale
    front = _u(rng, (0.8, 2.5)) * scale
    depth = _u(rng, (2.0, 6.0)) * scale
    return Box(side * (_u(rng, (0.5, 1.2)) * scale + width / 2), front + depth / 2,
               width, depth, height)


def _box(rng, fam: SceneFamily, h: float, hfov: float) -> Box:
    unit = h if fam.relative_to_height else 1.0
    width = _u(rng, fam.obstacle_width) * unit
    depth = _u(rng, fam.obstacle_depth) * unit
    height = _u(rng, fam.obstacle_height) * unit
    front = _u(rng, fam.distance) * unit
    half = 0.8 * front * math.tan(math.radians(hfov) / 2)
    return Box(_u(rng, (-half, half)), front + depth / 2, width, depth, height)


def draw_scene(family: str | SceneFamily, seed: int, *, width: int = 320, height: int = 240,
               frames: int | None = None, supersample: int | None = None) -> SceneParams:
    """The scene of ``family`` for ``seed`` (deterministic).

    Parameters
    ----------
    family : str or SceneFamily
        A key of :data:`FAMILIES`, or a family.
    seed : int
        Any non-negative integer; also the scene's texture and noise seed.
    width, height : int
        Image size (the field of view is drawn, the focal length follows).
    frames, supersample : int, optional
        Override the family's (:data:`SCENE_FRAMES` = 22 frames, supersample 2).

    Returns
    -------
    SceneParams

    Raises
    ------
    ValueError
        For an unknown family or a negative seed.
    """
    if isinstance(family, str):
        if family not in FAMILIES:
            raise ValueError(f"unknown scene family {family!r}; choose from "
                             f"{', '.join(FAMILIES)}")
        family = FAMILIES[family]
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, not {seed!r}")
    fam = family
    rng = np.random.default_rng([zlib.crc32(fam.name.encode()), seed])
    n = fam.frames if frames is None else frames
    h = _u(rng, fam.height_m)
    pitch = _u(rng, fam.pitch_deg)
    hfov = _u(rng, fam.hfov_deg)
    f = width / 2 / math.tan(math.radians(hfov) / 2)
    th = math.radians(pitch)
    s_bottom = (height - 1) / 2 * math.cos(th) + f * math.sin(th)
    if fam.speed_m is not None:
        speed = _u(rng, fam.speed_m)
    else:
        speed = _u(rng, fam.v_bottom_px) * f * h / s_bottom ** 2
    yaw0 = _u(rng, (-fam.yaw_max, fam.yaw_max))
    if fam.yaw_drift > 0:
        yaw1 = float(np.clip(yaw0 + _u(rng, (-fam.yaw_drift, fam.yaw_drift)),
                             -fam.yaw_max, fam.yaw_max))
        yaw = tuple(float(v) for v in np.linspace(yaw0, yaw1, n))
    else:
        yaw = yaw0
    texture = fam.textures[int(rng.integers(len(fam.textures)))]
    background = fam.backgrounds[int(rng.integers(len(fam.backgrounds)))]
    backdrop = _u(rng, fam.wall_distance) / 0.4 * h if rng.random() < fam.wall_probability \
        else None
    noise = _u(rng, fam.noise_std) if rng.random() < fam.noise_probability else 0.0
    flicker = _u(rng, fam.gain_flicker) if rng.random() < fam.flicker_probability else 0.0
    if fam.flicker_with_noise and noise == 0:
        flicker = 0.0
    lo, hi = fam.obstacles
    count = int(rng.integers(lo, hi + 1))
    boxes: list[Box] = []
    path = Box(0.0, 0.0, 0.3 + 0.1 * h, 2 * (speed * n + 0.3), 10.0)   # the camera's way
    wanted = count
    if count and rng.random() < fam.kerb_probability:
        for _ in range(20):
            k = _kerb(rng, fam, h)
            if not _overlaps(k, [path]):
                boxes.append(k)
                break
        wanted = count - 1
    tries = 0
    while len(boxes) < count and tries < 50 and wanted > 0:
        tries += 1
        b = _box(rng, fam, h, hfov)
        if not _overlaps(b, boxes + [path]):
            boxes.append(b)
    kw = dict(width=width, height=height, frames=n, height_m=h, pitch_deg=pitch,
              speed=speed, yaw=yaw, boxes=tuple(boxes), focal_px=f, seed=seed,
              supersample=fam.supersample if supersample is None else supersample,
              backdrop_m=backdrop, noise_std=noise, floor_texture=texture,
              background=background, gain_flicker=flicker)
    return SceneParams(**kw)
