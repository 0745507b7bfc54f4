"""Scoring obstacle masks against the scene generator's ground truth.

Keys (:meth:`ObstacleScore.result`), all totals over every scored frame of
every scene; only pixels with a valid flow are scored (the flow core's border,
and for the estimated flow the pixels the ridge estimator flags):

``precision``
    detected pixels that are obstacle / detected pixels.
``recall``
    detected obstacle pixels / obstacle pixels.
``iou``
    TP / (TP + FP + FN).
``object_recall``
    fraction of (obstacle instance, frame) pairs *that are detectable* in
    which at least 30 % of the instance's detectable pixels are detected.
``floor_fp_rate``
    floor pixels marked obstacle / floor pixels (a scene without obstacles
    contributes to this key only).
``yaw_error_rad_per_frame``
    mean absolute error of the yaw estimate against camera.json (a frame
    without an estimate counts as estimate 0).

Detectable (our definition)
---------------------------
A detector that sees only ``v`` can find an obstacle pixel only where its flow
disagrees with the floor's.  With the exact flow ``v`` of the pixel, the true
speed ``V`` and yaw ``w`` of the frame (camera.json; the flow at frame ``t``
spans frames ``t-1 .. t+1``, so the mean of values ``t-1`` and ``t``), the
ground-plane flow ``g(y) - (w/f) s(y) x`` (``g = V s^2 / (f h)``, 0 where
``s <= 0``) and the normalised residual::

    r = (v - g(y) + (w/f) s(y) x) / (g(y) + 0.1 px/frame)

an obstacle pixel is *detectable* when ``r > 0.5`` (below the horizon, where
obstacles are nearer than the floor) or ``|r| > 0.5`` (where ``s <= 0``: no
floor, any motion relative to the points at infinity).  The 0.1 px/frame
noise floor is the resolution of a flow estimator, about 3x the ``paper``
core's rms error of ``v`` on the floor (0.01-0.035 px/frame driving straight,
0.03-0.07 in the turns); a motion difference below 0.05 px/frame is below it.
The detectable pixels are then opened with a 3x3 square (slivers thinner than
3 pixels cannot survive any spatial smoothing), and an instance counts in a
frame when at least 50 detectable pixels remain.  Without the exact flow
every valid obstacle pixel is detectable.

Instances: the scene generator's per-box labels (:func:`ridgeflow.golden.obstacle.scene.pixel_geometry`,
``LABEL_BOX0 + i``) when the scene can be rebuilt from its camera.json, else
the 8-connected components of the ground-truth mask.  Floor pixels: label
``LABEL_FLOOR`` when rebuilt, else the non-obstacle pixels below the horizon.
"""

from __future__ import annotations


import cv2
import numpy as np

from ridgeflow.golden.obstacle.model import Camera

__all__ = [
    "DETECT_NOISE_PX", "DETECT_THRESHOLD", "MIN_DETECTABLE_PX", "OBJECT_FRACTION",
    "precision", "recall", "iou", "floor_fp_rate", "object_recall",
    "yaw_error_rad_per_frame", "detectable_mask", "connected_instances",
    "scene_params_from_camera", "scene_labels", "motion_at", "ObstacleScore", "KEYS",
]

DETECT_NOISE_PX = 0.1
DETECT_THRESHOLD = 0.5
MIN_DETECTABLE_PX = 50
OBJECT_FRACTION = 0.3
KEYS = ("precision", "recall", "iou", "object_recall", "floor_fp_rate",
        "yaw_error_rad_per_frame")


def _b(a, shape=None):
    a = np.asarray(a, dtype=bool)
    if shape is not None and a.shape != shape:
        raise ValueError(f"mask shape {a.shape} differs from {shape}")
    return a


def _ratio(a, b) -> float:
    return float(a) / float(b) if b else 0.0


def _scored(pred, gt, valid):
    pred = _b(pred)
    gt = _b(gt, pred.shape)
    valid = np.ones(pred.shape, bool) if valid is None else _b(valid, pred.shape)
    return pred & valid, gt & valid, valid


def precision(pred, gt, valid=None) -> float:
    """Detected pixels that are obstacle (0 when nothing is detected)."""
    p, g, _ = _scored(pred, gt, valid)
    return _ratio(np.count_nonzero(p & g), np.count_nonzero(p))


def recall(pred, gt, valid=None) -> float:
    """Obstacle pixels detected (0 without obstacle pixels)."""
    p, g, _ = _scored(pred, gt, valid)
    return _ratio(np.count_nonzero(p & g), np.count_nonzero(g))


def iou(pred, gt, valid=None) -> float:
    p, g, _ = _scored(pred, gt, valid)
    return _ratio(np.count_nonzero(p & g), np.count_nonzero(p | g))


def floor_fp_rate(pred, floor, valid=None) -> float:
    """Floor pixels marked obstacle."""
    p, f, _ = _scored(pred, floor, valid)
    return _ratio(np.count_nonzero(p & f), np.count_nonzero(f))


def _instances_hit(pred, instances, detectable, valid):
    """(counted, hit) instances of one frame."""
    pred = _b(pred)
    instances = np.asarray(instances)
    det = _b(detectable, pred.shape) & (valid if valid is not None else True)
    if det.any():
        det = cv2.morphologyEx(det.astype(np.uint8), cv2.MORPH_OPEN,
                               np.ones((3, 3), np.uint8)) > 0
    counted = hit = 0
    for lab in np.unique(instances[instances > 0]):
        dm = det & (instances == lab)
        nd = int(np.count_nonzero(dm))
        if nd < MIN_DETECTABLE_PX:
            continue
        counted += 1
        hit += int(np.count_nonzero(pred & dm) >= OBJECT_FRACTION * nd)
    return counted, hit


def object_recall(pred, instances, detectable=None, valid=None) -> float:
    """One frame: fraction of detectable instances with >= 30 % of their detectable
    pixels detected (``instances``: int labels, 0 = none; ``detectable`` defaults
    to every instance pixel).  0 when no instance is detectable."""
    instances = np.asarray(instances)
    if detectable is None:
        detectable = instances > 0
    c, h = _instances_hit(pred, instances, detectable, None if valid is None else _b(valid))
    return _ratio(h, c)


def yaw_error_rad_per_frame(estimates, truths) -> float:
    """Mean absolute error; ``None`` estimates count as 0."""
    est = np.array([0.0 if e is None else float(e) for e in estimates])
    tru = np.asarray(truths, dtype=np.float64)
    if est.shape != tru.shape:
        raise ValueError("as many estimates as truths are needed")
    return float(np.mean(np.abs(est - tru))) if est.size else 0.0


# --------------------------------------------------------------------------
# Ground truth from a scene directory
# --------------------------------------------------------------------------

def motion_at(cam: dict, t: int) -> tuple[float, float]:
    """(speed m/frame, yaw rad/frame) that the central-difference flow of frame
    ``t`` sees: the mean of values ``t-1`` and ``t`` (value -1 repeats 0)."""
    def val(key, k):
        v = cam.get(key, 0.0)
        if isinstance(v, (list, tuple)):
            if not v:
                return 0.0
            return float(v[min(max(k, 0), len(v) - 1)])
        return float(v)
    return ((val("speed_m_per_frame", t - 1) + val("speed_m_per_frame", t)) / 2,
            (val("yaw_rad_per_frame", t - 1) + val("yaw_rad_per_frame", t)) / 2)


def detectable_mask(exact_v, camera: Camera, speed: float, yaw: float) -> np.ndarray:
    """Pixels whose exact ``v`` disagrees with the true ground plane (see module doc)."""
    exact_v = np.asarray(exact_v, dtype=np.float64)
    h, w = exact_v.shape
    g, rot = camera.ground_flow(w, h, speed, yaw)
    r = (exact_v - g - rot) / (g + DETECT_NOISE_PX)
    s = camera.s_rows(h)[:, None]
    return np.where(s > 0, r > DETECT_THRESHOLD, np.abs(r) > DETECT_THRESHOLD)


def connected_instances(mask) -> np.ndarray:
    """8-connected components of a binary mask (0 = background)."""
    _, lab = cv2.connectedComponents(_b(mask).astype(np.uint8), connectivity=8)
    return lab.astype(np.int32)


def scene_params_from_camera(cam: dict):
    """Rebuild the :class:`ridgeflow.golden.obstacle.scene.SceneParams` of a camera.json, or None."""
    from ridgeflow.golden.obstacle.scene import Box, SceneParams
    try:
        boxes = tuple(Box(o["x_m"], o["z_m"], o["width_m"], o["depth_m"], o["height_m"])
                      for o in cam.get("obstacles", []))
        backdrop = None
        above = str(cam.get("above_horizon", ""))
        if above.startswith("textured wall at world Z = "):
            backdrop = float(above.split("=")[1].split()[0])
        return SceneParams(width=int(cam["width"]), height=int(cam["height"]),
                           frames=int(cam["frames"]), height_m=cam["height_m"],
                           pitch_deg=cam["pitch_deg"], speed=cam["speed_m_per_frame"],
                           yaw=cam["yaw_rad_per_frame"], boxes=boxes,
                           focal_px=cam["focal_px"], cx=cam["cx"], cy=cam["cy"],
                           seed=int(cam.get("seed", 0)), supersample=1,
                           backdrop_m=backdrop)
    except (KeyError, TypeError, ValueError, IndexError):
        return None


def scene_labels(params, t: int) -> np.ndarray:
    """Per-pixel labels of frame ``t`` (:func:`ridgeflow.golden.obstacle.scene.pixel_geometry`)."""
    from ridgeflow.golden.obstacle.scene import pixel_geometry
    return pixel_geometry(params, t).labels


class ObstacleScore:
    """Accumulates the totals; :meth:`result` gives the keys of the module doc."""

    def __init__(self):
        self.tp = self.fp = self.fn = 0
        self.floor = self.floor_fp = 0
        self.counted = self.hit = 0
        self.frames = 0
        self.yaw_abs: list[float] = []

    def add(self, pred, gt, valid, floor, instances=None, detectable=None,
            yaw_estimate=None, yaw_true=None):
        """One frame.  ``instances`` defaults to the connected components of
        ``gt``; ``detectable`` to every obstacle pixel."""
        pred, gt, valid = _scored(pred, gt, valid)
        floor = _b(floor, pred.shape) & valid & ~gt
        self.tp += int(np.count_nonzero(pred & gt))
        self.fp += int(np.count_nonzero(pred & ~gt))
        self.fn += int(np.count_nonzero(~pred & gt))
        self.floor += int(np.count_nonzero(floor))
        self.floor_fp += int(np.count_nonzero(pred & floor))
        if gt.any():
            if instances is None:
                instances = connected_instances(gt)
            instances = np.where(gt, np.asarray(instances), 0)
            if detectable is None:
                detectable = gt
            c, h = _instances_hit(pred, instances, _b(detectable, pred.shape) & gt, valid)
            self.counted += c
            self.hit += h
        if yaw_true is not None:
            self.yaw_abs.append(abs((0.0 if yaw_estimate is None else yaw_estimate) - yaw_true))
        self.frames += 1

    def merge(self, other: "ObstacleScore"):
        for k in ("tp", "fp", "fn", "floor", "floor_fp", "counted", "hit", "frames"):
            setattr(self, k, getattr(self, k) + getattr(other, k))
        self.yaw_abs += other.yaw_abs

    def result(self) -> dict:
        return {
            "precision": _ratio(self.tp, self.tp + self.fp),
            "recall": _ratio(self.tp, self.tp + self.fn),
            "iou": _ratio(self.tp, self.tp + self.fp + self.fn),
            "object_recall": _ratio(self.hit, self.counted),
            "floor_fp_rate": _ratio(self.floor_fp, self.floor),
            "yaw_error_rad_per_frame": float(np.mean(self.yaw_abs)) if self.yaw_abs else 0.0,
            "instances": self.counted,
            "instances_found": self.hit,
            "pixels": {"tp": self.tp, "fp": self.fp, "fn": self.fn,
                       "floor": self.floor, "floor_fp": self.floor_fp},
            "frames_scored": self.frames,
        }
