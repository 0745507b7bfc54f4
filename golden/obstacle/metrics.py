"""Scoring obstacle masks against the scene generator's ground truth.

Keys (:meth:`ObstacleScore.result`), all totals over every scored frame of
every scene; only pixels with a valid flow are scored (the flow core's border,
and for the estimated flow the pixels the ridge estimator flags).  A ratio
whose denominator is 0 has no value: ``None`` (JSON ``null``), never 0; the
totals of many scenes add the counts, so a scene without a value leaves the
others' ratio as it is.

``precision``
    detected pixels that are obstacle / detected pixels.
``recall``
    detected obstacle pixels / obstacle pixels (the *pixel recall*).
``iou``
    TP / (TP + FP + FN).
``object_recall``
    fraction of (obstacle instance, frame) pairs *that are detectable*
    (``object_frames``) in which at least 30 % of the instance's detectable
    pixels are detected (``object_frames_found``).
``steady_object_recall``
    the same over every frame but each sequence's first scored frame (its
    first flow field, where the detector's history is empty).
``track_recall``
    fraction of the obstacle *tracks* -- one instance over its sequence --
    detected (the rule of ``object_recall``) in at least one of the first
    three frames in which it is detectable (fewer when the sequence ends
    before).  ``tracks``: the tracks detectable in at least one frame.
``detection_delay_frames``
    median, over the tracks detected in some frame, of the frames from the
    track's first detectable frame to its first detected one (0: detected at
    once).  A track never detected has no delay: it is left out of the
    median and counted in ``tracks_never_detected`` (``tracks_detected`` +
    ``tracks_never_detected`` = ``tracks``).
``floor_fp_rate``
    floor pixels marked obstacle / floor pixels (a scene without obstacles
    contributes to this key only).
``yaw_error_rad_per_frame``
    mean absolute error of the yaw estimate against camera.json (a frame
    without an estimate counts as estimate 0).
``instances``
    the obstacles of the scored sequences: for a scene, every box its
    ``camera.json`` lists (whether or not it is ever detectable);
    ``instances_found``: those detected in at least one frame.  Without
    instance labels that hold over a sequence (ground-truth masks only) there
    are no tracks: each frame's connected components count apart, or, when
    the scene lists its boxes, the list counts and ``instances_found`` has no
    value.

Frames are a sequence's scored frames in order (one per flow field), counted
from 0; the track keys need the frame's sequence and position
(:meth:`ObstacleScore.add`).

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
    "COUNT_KEYS", "FRAME_KEYS", "TRACK_WINDOW", "median",
]

DETECT_NOISE_PX = 0.1
DETECT_THRESHOLD = 0.5
MIN_DETECTABLE_PX = 50
OBJECT_FRACTION = 0.3
#: A track is found in time when detected in one of its first this many detectable frames.
TRACK_WINDOW = 3
#: The scores (ratios and the delay; ``None`` where they have no value).
KEYS = ("precision", "recall", "iou", "object_recall", "floor_fp_rate",
        "yaw_error_rad_per_frame", "steady_object_recall", "track_recall",
        "detection_delay_frames")
#: The counts behind them.
COUNT_KEYS = ("instances", "instances_found", "object_frames", "object_frames_found",
              "tracks", "tracks_detected", "tracks_never_detected", "frames_scored")
#: The keys that mean something for frames taken apart from their sequences.
FRAME_KEYS = ("precision", "recall", "iou", "object_recall", "floor_fp_rate",
              "yaw_error_rad_per_frame", "object_frames", "object_frames_found",
              "frames_scored")


def _b(a, shape=None):
    a = np.asarray(a, dtype=bool)
    if shape is not None and a.shape != shape:
        raise ValueError(f"mask shape {a.shape} differs from {shape}")
    return a


def _ratio(a, b) -> float | None:
    """``a / b``, or None (no value) when ``b`` is 0."""
    return float(a) / float(b) if b else None


def median(values) -> float | None:
    """The median of ``values`` (the mean of the middle two for an even count),
    None for none."""
    v = sorted(values)
    if not v:
        return None
    mid = len(v) // 2
    return float(v[mid]) if len(v) % 2 else (v[mid - 1] + v[mid]) / 2


def _scored(pred, gt, valid):
    pred = _b(pred)
    gt = _b(gt, pred.shape)
    valid = np.ones(pred.shape, bool) if valid is None else _b(valid, pred.shape)
    return pred & valid, gt & valid, valid


def precision(pred, gt, valid=None) -> float:
    """Detected pixels that are obstacle (None when nothing is detected)."""
    p, g, _ = _scored(pred, gt, valid)
    return _ratio(np.count_nonzero(p & g), np.count_nonzero(p))


def recall(pred, gt, valid=None) -> float:
    """Obstacle pixels detected (None without obstacle pixels)."""
    p, g, _ = _scored(pred, gt, valid)
    return _ratio(np.count_nonzero(p & g), np.count_nonzero(g))


def iou(pred, gt, valid=None) -> float:
    """TP / (TP + FP + FN) (None when neither mask has a pixel)."""
    p, g, _ = _scored(pred, gt, valid)
    return _ratio(np.count_nonzero(p & g), np.count_nonzero(p | g))


def floor_fp_rate(pred, floor, valid=None) -> float:
    """Floor pixels marked obstacle (None without floor pixels)."""
    p, f, _ = _scored(pred, floor, valid)
    return _ratio(np.count_nonzero(p & f), np.count_nonzero(f))


def _instances_hit(pred, instances, detectable, valid):
    """``{label: hit}`` of the detectable instances of one frame."""
    pred = _b(pred)
    instances = np.asarray(instances)
    det = _b(detectable, pred.shape) & (valid if valid is not None else True)
    if det.any():
        det = cv2.morphologyEx(det.astype(np.uint8), cv2.MORPH_OPEN,
                               np.ones((3, 3), np.uint8)) > 0
    hits = {}
    for lab in np.unique(instances[instances > 0]):
        dm = det & (instances == lab)
        nd = int(np.count_nonzero(dm))
        if nd < MIN_DETECTABLE_PX:
            continue
        hits[int(lab)] = bool(np.count_nonzero(pred & dm) >= OBJECT_FRACTION * nd)
    return hits


def object_recall(pred, instances, detectable=None, valid=None) -> float:
    """One frame: fraction of detectable instances with >= 30 % of their detectable
    pixels detected (``instances``: int labels, 0 = none; ``detectable`` defaults
    to every instance pixel).  None when no instance is detectable."""
    instances = np.asarray(instances)
    if detectable is None:
        detectable = instances > 0
    hits = _instances_hit(pred, instances, detectable, None if valid is None else _b(valid))
    return _ratio(sum(hits.values()), len(hits))


def yaw_error_rad_per_frame(estimates, truths) -> float:
    """Mean absolute error; ``None`` estimates count as 0 (None without truths)."""
    est = np.array([0.0 if e is None else float(e) for e in estimates])
    tru = np.asarray(truths, dtype=np.float64)
    if est.shape != tru.shape:
        raise ValueError("as many estimates as truths are needed")
    return float(np.mean(np.abs(est - tru))) if est.size else None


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
    """Accumulates the totals; :meth:`result` gives the keys of the module doc.

    Frames are added one at a time (:meth:`add`) or as other scores
    (:meth:`merge`); a frame belongs to a *sequence* (any hashable name: a
    scene) at a *position* (its scored frames from 0), which the track keys
    and ``steady_object_recall`` need.
    """

    def __init__(self):
        self.tp = self.fp = self.fn = 0
        self.floor = self.floor_fp = 0
        self.counted = self.hit = 0
        self.steady_counted = self.steady_hit = 0
        self.frames = 0
        self.yaw_abs: list[float] = []
        self.listed: dict = {}            # sequence -> obstacles it lists
        self.untracked = self.untracked_found = 0
        self.unidentified: set = set()    # sequences that list obstacles but label no tracks
        self.tracks: dict = {}            # (sequence, label) -> [(frame, hit)], detectable frames
        self._next: dict = {}             # sequence -> the next frame's default position
        self._own = object()              # the default sequence of this score's frames

    def add(self, pred, gt, valid, floor, instances=None, detectable=None,
            yaw_estimate=None, yaw_true=None, *, sequence=None, frame=None,
            obstacles=None, tracked=None):
        """One frame.

        Parameters
        ----------
        pred, gt, valid, floor : array_like of bool, (H, W)
            The mask, the ground truth's obstacle pixels, the scored pixels and
            the floor pixels.
        instances : array_like of int, optional
            Instance labels (0 = none); default: the connected components of
            ``gt``, which hold for this frame only.
        detectable : array_like of bool, optional
            Default: every obstacle pixel.
        yaw_estimate, yaw_true : float, optional
        sequence : hashable, optional
            The sequence of the frame (default: one of this score's own).  With
            ``obstacles``, label ``i`` of ``instances`` is obstacle ``i`` of the
            sequence in every frame of it: a track.
        frame : int, optional
            The frame's position in its sequence (0 = its first scored frame);
            default: the frames added to this score for the sequence so far.
        obstacles : int, optional
            How many obstacles the sequence lists (the ``instances``); None: the
            instances are this frame's labels.
        tracked : bool, optional
            Whether label ``i`` of ``instances`` is obstacle ``i`` of the
            sequence in every frame of it (a track); default: when both
            ``obstacles`` and ``instances`` are given.
        """
        pred, gt, valid = _scored(pred, gt, valid)
        seq = self._own if sequence is None else sequence
        if frame is None:
            frame = self._next.get(seq, 0)
        frame = int(frame)
        self._next[seq] = max(self._next.get(seq, 0), frame + 1)
        if tracked is None:
            tracked = obstacles is not None and instances is not None
        if obstacles is not None:
            self.listed[seq] = max(self.listed.get(seq, 0), int(obstacles))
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
            hits = _instances_hit(pred, instances, _b(detectable, pred.shape) & gt, valid)
            self.counted += len(hits)
            self.hit += sum(hits.values())
            if frame > 0:
                self.steady_counted += len(hits)
                self.steady_hit += sum(hits.values())
            if tracked:
                for lab, hit in hits.items():
                    self.tracks.setdefault((seq, lab), []).append((frame, hit))
            elif obstacles is None:
                self.untracked += len(np.unique(instances[instances > 0]))
                self.untracked_found += sum(hits.values())
        if obstacles is not None and not tracked:
            self.unidentified.add(seq)
        if yaw_true is not None:
            self.yaw_abs.append(abs((0.0 if yaw_estimate is None else yaw_estimate) - yaw_true))
        self.frames += 1

    def merge(self, other: "ObstacleScore"):
        for k in ("tp", "fp", "fn", "floor", "floor_fp", "counted", "hit", "steady_counted",
                  "steady_hit", "frames", "untracked", "untracked_found"):
            setattr(self, k, getattr(self, k) + getattr(other, k))
        self.yaw_abs += other.yaw_abs
        self.unidentified |= other.unidentified
        for seq, n in other.listed.items():
            self.listed[seq] = max(self.listed.get(seq, 0), n)
        for key, frames in other.tracks.items():
            self.tracks[key] = sorted(self.tracks.get(key, []) + frames)
        for seq, n in other._next.items():
            self._next[seq] = max(self._next.get(seq, 0), n)

    def _track_figures(self) -> dict:
        in_time = detected = 0
        delays = []
        for frames in self.tracks.values():
            frames = sorted(frames)
            first_hit = next((f for f, hit in frames if hit), None)
            if first_hit is None:
                continue
            detected += 1
            delays.append(first_hit - frames[0][0])
            in_time += any(hit for _, hit in frames[:TRACK_WINDOW])
        n = len(self.tracks)
        return {"track_recall": _ratio(in_time, n), "detection_delay_frames": median(delays),
                "tracks": n, "tracks_detected": detected, "tracks_never_detected": n - detected}

    def result(self) -> dict:
        t = self._track_figures()
        return {
            "precision": _ratio(self.tp, self.tp + self.fp),
            "recall": _ratio(self.tp, self.tp + self.fn),
            "iou": _ratio(self.tp, self.tp + self.fp + self.fn),
            "object_recall": _ratio(self.hit, self.counted),
            "steady_object_recall": _ratio(self.steady_hit, self.steady_counted),
            "track_recall": t["track_recall"],
            "detection_delay_frames": t["detection_delay_frames"],
            "floor_fp_rate": _ratio(self.floor_fp, self.floor),
            "yaw_error_rad_per_frame": float(np.mean(self.yaw_abs)) if self.yaw_abs else None,
            "instances": sum(self.listed.values()) + self.untracked,
            "instances_found": (None if self.unidentified
                                else t["tracks_detected"] + self.untracked_found),
            "object_frames": self.counted,
            "object_frames_found": self.hit,
            "tracks": t["tracks"],
            "tracks_detected": t["tracks_detected"],
            "tracks_never_detected": t["tracks_never_detected"],
            "pixels": {"tp": self.tp, "fp": self.fp, "fn": self.fn,
                       "floor": self.floor, "floor_fp": self.floor_fp},
            "frames_scored": self.frames,
        }
