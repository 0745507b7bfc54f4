"""Obstacle masks from the flow of scenes, frame directories or videos, written and scored (``ridgeflow obstacles``).

DIR is one of

* a scene directory (``frameNNNN.png`` and ``camera.json``, as ``ridgeflow
  scene`` writes it), or a directory of such scene directories;
* a plain directory of frames (any image names, natural order) or a video
  file (anything OpenCV reads: mp4, avi, ...), with ``--camera FILE``: real
  footage, no ground truth needed.

The camera file (``--camera``; for a scene directory its ``camera.json`` by
default) is a JSON object with the numbers ``focal_px`` (focal length in
pixels, > 0), ``cx`` and ``cy`` (principal point, in pixels, pixel centres
at integer coordinates, column and row; within one frame size of the image,
``-W <= cx <= 2 W`` and ``-H <= cy <= 2 H``), ``height_m`` (camera height
above the floor, metres, > 0) and ``pitch_deg`` (downward pitch of the
optical axis, degrees, in (-90, 90)); optional ``width`` and ``height`` (the
image size these are for: the frames must have it).  Other keys are
ignored.  A missing or bad field is one error line naming it.  ``--resize
WxH`` scales the frames (OpenCV's area filter) and the camera's focal length
and principal point with them; ``--max-frames N`` keeps the first N frames.
The frames (after ``--resize``) must be at least as large as the flow core's
window and the detector's spatial majority window (:func:`min_frame_size`;
33x17 for ``paper``); ``--resize`` takes at most 16384 pixels a side.

The flow comes from ``--model`` (``float`` flow -> the float obstacle model;
``fixed`` -> the integer obstacle model; ``hdl`` -> the flow core and the
obstacle pipeline simulated in Amaranth's simulator or Verilator,
``--backend``, each checked bit for bit against its integer model) or, with
``--flow gt``, from the scene's exact flow (``DIR/flow/*.flo``; quantised to
the flow core's s4.8 for the integer model; valid = all but the flow core's
border).

``--out OUTDIR`` writes, for every frame with a result (the flow core needs
``frames_needed`` frames around it: the first and last few have none),
``OUTDIR/masks/<frame>.png`` (255 = obstacle, named after the input frame;
``<videostem>_NNNNN`` for a video), ``OUTDIR/overlays/<frame>.png`` (the
mask in red over the frame), ``OUTDIR/overlay.gif`` (the overlays animated,
10 frames/s, at most the first 600; ``overlay.mp4`` when this OpenCV cannot
write GIFs) and ``OUTDIR/ego_motion.csv`` (per frame: ``frame``,
``yaw_rad_per_frame`` (positive = turning right), ``speed_m_per_frame``;
empty until the detector has an estimate); for a directory of scenes, under
``OUTDIR/<scene>/``.  ``--json`` scores against the ground-truth masks
(``--gt-masks``, default each scene's ``masks/``) with
:mod:`ridgeflow.golden.obstacle.metrics` and prints one JSON object.  At
least one of ``--out`` and ``--json`` is required.

When the flow core clamps more than 4 % of a flow field's pixels (the scene moves
beyond its range, docs/envelope.md), one warning line on stderr says so and what to
do (``--resize`` to a smaller size, a higher frame rate); the JSON's
``clamped_share`` is the largest share of any field.
"""

from __future__ import annotations

import csv
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from ridgeflow.golden.io.atomic import atomic_path, atomic_write
from ridgeflow.golden.io.flo import read_flo, unknown_mask
from ridgeflow.golden.io.images import (list_frames, load_grey, load_sequence, save_grey_png,
                                        save_rgb_png)
from ridgeflow.golden.flow.model import interior_mask
from ridgeflow.golden.obstacle.model import Camera, ObstacleParams, obstacle_model, quantise_flow
from ridgeflow.golden.obstacle.metrics import (COUNT_KEYS, KEYS, ObstacleScore,
                                     connected_instances, detectable_mask, motion_at,
                                     scene_labels, scene_params_from_camera)
from ridgeflow.golden.obstacle.scene import LABEL_BOX0, LABEL_FLOOR

from ridgeflow.sim.errors import InputError, check_not_input
from ridgeflow.sim.flow_files import check_flow_size, min_flow_size
from ridgeflow.sim.flow_source import config_or_error, flow_fields
from ridgeflow.sim.range_guard import RESIZE_ADVICE, RangeGuard

__all__ = ["CAMERA_FIELDS", "Sequence", "find_scenes", "read_camera_file", "open_inputs",
           "min_frame_size", "check_frame_size", "check_principal_point",
           "detect_scene", "obstacles", "score_frame", "frame_truth", "score_against",
           "write_animation", "ANIMATION_FRAMES"]

#: The camera file's required fields.
CAMERA_FIELDS = ("focal_px", "cx", "cy", "height_m", "pitch_deg")
#: ``--resize`` takes at most this many pixels a side: larger frames would fill the
#: memory (and the hardware, ``--model hdl``, takes at most 4096).
MAX_RESIZE = 16384
#: At most this many frames go into the animated overlay.
ANIMATION_FRAMES = 600


@dataclass
class Sequence:
    """One input sequence: its frames (uint8 grey), their names, the camera, the
    camera file's dict, and the scene directory that holds its ground truth
    (None for footage: a video, or frames without a scene's files)."""

    name: str
    frames: list
    names: list
    camera: Camera
    cam: dict
    scene: Path | None


def find_scenes(directory) -> list[Path]:
    """The scene directories of DIR: DIR itself if it holds frames, else its
    sub-directories that do (sorted by name)."""
    d = Path(directory)
    if not d.is_dir():
        raise InputError(f"no such scene directory: {d}")
    if list_frames(d):
        return [d]
    scenes = sorted(p for p in d.iterdir() if p.is_dir() and list_frames(p))
    if not scenes:
        raise InputError(f"no frames in {d} nor in any sub-directory of it")
    return scenes


def read_camera_file(path: Path) -> tuple[Camera, dict]:
    """The camera of a camera file (see the module docstring); one-line
    :class:`InputError` naming the file and the field for anything wrong."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"no camera parameters: {path} does not exist (give --camera)")
    try:
        with open(path) as f:
            d = json.load(f)
    except json.JSONDecodeError as exc:
        raise InputError(f"bad camera parameters in {path}: not valid JSON ({exc})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"bad camera parameters in {path}: cannot read it ({exc})") from None
    if not isinstance(d, dict):
        raise InputError(f"bad camera parameters in {path}: expected a JSON object with "
                         f"{', '.join(CAMERA_FIELDS)}")
    missing = [k for k in CAMERA_FIELDS if k not in d]
    if missing:
        raise InputError(f"bad camera parameters in {path}: missing field"
                         f"{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    for k in CAMERA_FIELDS + ("width", "height"):
        if k not in d:
            continue
        v = d[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"bad camera parameters in {path}: field {k} must be a finite "
                             f"number, not {v!r}")
        if k in ("width", "height") and (v != int(v) or v < 1):
            raise InputError(f"bad camera parameters in {path}: field {k} must be a positive "
                             f"integer, not {v!r}")
    try:
        return Camera.from_dict(d), d
    except ValueError as exc:
        msg = str(exc).replace("camera ", "field ", 1)
        raise InputError(f"bad camera parameters in {path}: {msg}") from None


def _load_frames(scene: Path):
    paths = list_frames(scene)
    if not paths:
        raise InputError(f"no frames in {scene}")
    frames = []
    for p in paths:
        try:
            frames.append(load_grey(p))
        except (ValueError, OSError) as exc:
            raise InputError(str(exc)) from None
    h, w = frames[0].shape
    for p, f in zip(paths, frames):
        if f.shape != (h, w):
            raise InputError(f"frame {p.name} is {f.shape[1]}x{f.shape[0]}, expected {w}x{h} "
                           f"like {paths[0].name}")
    return frames, [p.name for p in paths]


def _parse_size(text) -> tuple[int, int] | None:
    if text is None:
        return None
    w, sep, h = str(text).lower().partition("x")
    if not sep or not w.isdigit() or not h.isdigit() or int(w) < 1 or int(h) < 1:
        raise InputError(f"--resize expects WxH (two positive integers), not {text!r}")
    if int(w) > MAX_RESIZE or int(h) > MAX_RESIZE:
        raise InputError(f"--resize {text} is larger than {MAX_RESIZE} pixels a side")
    return int(w), int(h)


def min_frame_size(cfg, params: ObstacleParams | None = None, model="fixed") -> tuple[int, int]:
    """``(width, height)``: the smallest frames whose flow and obstacle mask have a
    full window somewhere.  The flow core's window (``2 * cfg.border + 1`` both ways;
    with ``model="hdl"`` at least the hardware's row loop's minimum width,
    :func:`ridgeflow.sim.flow_files.min_flow_size`), the detector's spatial majority
    (``spatial_width`` x ``spatial_size``) and its pre-filter of ``v``
    (``len(prefilter_taps)`` both ways)."""
    params = params or ObstacleParams()
    flow_w, flow_h = min_flow_size(cfg, model)
    taps = len(params.prefilter_taps)
    return (max(flow_w, params.spatial_width, taps),
            max(flow_h, params.spatial_size, taps))


def check_frame_size(size, minimum, what) -> None:
    """:class:`InputError` when ``size`` ``(w, h)`` is below ``minimum`` in either
    dimension; ``what`` names the size, e.g. ``--resize 8x8`` or ``the frames of X
    (16x16)``."""
    (w, h), (mw, mh) = size, minimum
    if w < mw or h < mh:
        verb = "is" if what.startswith("--") else "are"
        raise InputError(f"{what} {verb} smaller than the {mw}x{mh} that the flow core's and "
                         f"the detector's windows need")


def check_principal_point(camera: Camera, width: int, height: int, cam_path) -> None:
    """:class:`InputError` unless the principal point ``(cx, cy)`` lies within one frame
    size of the ``width`` x ``height`` image (``-width <= cx <= 2 width``, the same for
    ``cy`` and ``height``): farther out, the camera file does not belong to the frames."""
    for name, v, size in (("cx", camera.cx, width), ("cy", camera.cy, height)):
        if not -size <= v <= 2 * size:
            raise InputError(f"bad camera parameters in {cam_path}: field {name} {v:g} is "
                             f"far outside the {width}x{height} frames (the principal point "
                             f"must lie within one frame size of the image: {name} in "
                             f"[{-size}, {2 * size}])")


def _resized(seq: Sequence, size, cam_path) -> Sequence:
    """The sequence scaled to ``size`` (frames and camera)."""
    h, w = seq.frames[0].shape
    if size is None or size == (w, h):
        return seq
    nw, nh = size
    sx, sy = nw / w, nh / h
    frames = [cv2.resize(f, (nw, nh), interpolation=cv2.INTER_AREA) for f in seq.frames]
    c = seq.camera
    cam = dict(seq.cam, focal_px=c.focal_px * math.sqrt(sx * sy),
               cx=(c.cx + 0.5) * sx - 0.5, cy=(c.cy + 0.5) * sy - 0.5, width=nw, height=nh)
    try:
        camera = Camera.from_dict(cam)
    except ValueError as exc:
        raise InputError(f"bad camera parameters in {cam_path} after --resize: {exc}") from None
    return Sequence(seq.name, frames, seq.names, camera, cam, None)


def _check_size(seq: Sequence, cam_path):
    h, w = seq.frames[0].shape
    cam = seq.cam
    if "width" in cam and "height" in cam and (cam["width"], cam["height"]) != (w, h):
        raise InputError(f"the camera parameters in {cam_path} are for {cam['width']}x"
                         f"{cam['height']} images, the frames of {seq.name} are {w}x{h}")


def open_inputs(directory, camera=None, resize=None, max_frames=None) -> list[Sequence]:
    """The sequences of DIR (see the module docstring), loaded and checked."""
    path = Path(directory)
    size = _parse_size(resize)
    if max_frames is not None and max_frames < 1:
        raise InputError(f"--max-frames must be at least 1, not {max_frames}")
    if path.is_file():                       # a video: footage
        if camera is None:
            raise InputError(f"{path} is a video: give its camera with --camera FILE")
        cam_obj, cam = read_camera_file(Path(camera))
        try:
            frames, names = load_sequence(path, 0, max_frames)
        except ValueError as exc:
            raise InputError(str(exc)) from None
        seqs = [Sequence(path.stem, frames, names, cam_obj, cam, None)]
    else:
        if not path.is_dir():
            raise InputError(f"no such scene directory, frame directory or video: {path}")
        seqs = []
        for s in find_scenes(path):
            cam_path = Path(camera) if camera is not None else s / "camera.json"
            cam_obj, cam = read_camera_file(cam_path)
            frames, names = _load_frames(s)
            if max_frames is not None:
                frames, names = frames[:max_frames], names[:max_frames]
            seqs.append(Sequence(s.name, frames, names, cam_obj, cam, s))
    out = []
    for seq in seqs:
        cam_path = Path(camera) if camera is not None else seq.scene / "camera.json"
        _check_size(seq, cam_path)
        h, w = seq.frames[0].shape
        check_principal_point(seq.camera, w, h, cam_path)
        if size is not None:
            seq = _resized(seq, size, cam_path)
        out.append(seq)
    return out


def _gt_flow_fields(scene: Path, names, shape, border):
    valid0 = interior_mask(shape, border)
    for i, name in enumerate(names):
        path = scene / "flow" / (Path(name).stem + ".flo")
        if not path.is_file():
            raise InputError(f"--flow gt: no exact flow {path}")
        try:
            flow = read_flo(path)
        except (ValueError, OSError) as exc:
            raise InputError(str(exc)) from None
        if flow.shape[:2] != shape:
            raise InputError(f"exact flow {path} is {flow.shape[1]}x{flow.shape[0]}, the frames "
                           f"are {shape[1]}x{shape[0]}")
        bad = unknown_mask(flow)
        yield i, np.where(bad[..., None], 0, flow).astype(np.float32), valid0 & ~bad


def _overlay(img: np.ndarray, mask: np.ndarray) -> np.ndarray:
    rgb = np.repeat(img[..., None], 3, axis=2).astype(np.float32)
    red = np.array([255.0, 0.0, 0.0], np.float32)
    rgb[mask] = 0.45 * rgb[mask] + 0.55 * red
    return np.clip(rgb + 0.5, 0, 255).astype(np.uint8)


def write_animation(out: Path, overlays, frame_ms=100) -> Path:
    """The RGB overlays as ``out/overlay.gif`` (OpenCV's animation writer), or as
    ``out/overlay.mp4`` (``mp4v``) when this OpenCV has no GIF writer; returns the path."""
    bgr = [np.ascontiguousarray(o[..., ::-1]) for o in overlays[:ANIMATION_FRAMES]]
    out.mkdir(parents=True, exist_ok=True)
    if hasattr(cv2, "imwriteanimation") and hasattr(cv2, "Animation"):
        anim = cv2.Animation()
        anim.frames = bgr
        anim.durations = [int(frame_ms)] * len(bgr)
        anim.loop_count = 0
        path = out / "overlay.gif"
        try:
            with atomic_path(path) as tmp:
                if not cv2.imwriteanimation(str(tmp), anim):
                    raise cv2.error("no GIF writer")
            return path
        except cv2.error:
            pass
    path = out / "overlay.mp4"
    h, w = bgr[0].shape[:2]
    with atomic_path(path) as tmp:
        writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), 1000 / frame_ms,
                                 (w, h))
        if not writer.isOpened():
            raise InputError(f"cannot write an animation to {out}: OpenCV has no GIF or MP4 "
                             f"writer")
        try:
            for f in bgr:
                writer.write(f)
        finally:
            writer.release()
    return path


def _write_ego_motion(path: Path, rows):
    with atomic_write(path, "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(["frame", "yaw_rad_per_frame", "speed_m_per_frame"])
        for name, yaw, speed in rows:
            wr.writerow([name, "" if yaw is None else f"{yaw:.7f}",
                         "" if speed is None else f"{speed:.7f}"])


def detect_scene(seq: Sequence, model="fixed", config="paper", backend="pysim",
                 flow="estimated", out=None, gt_masks=None, score=False, bar=None,
                 params: ObstacleParams | None = None, guard: RangeGuard | None = None) -> dict:
    """Detect obstacles in one sequence; write outputs and/or score.

    Returns ``{"frames": n, "score": ObstacleScore or None, "written": [...],
    "hardware": ...}``; ``guard`` (a :class:`~ridgeflow.sim.range_guard.RangeGuard`)
    observes the clamped pixels of the flow core's fields.
    """
    cfg = config_or_error(config)
    camera, cam, frames, names, scene = seq.camera, seq.cam, seq.frames, seq.names, seq.scene
    h, w = frames[0].shape
    kind = "float" if model == "float" else "fixed"
    det = obstacle_model(kind, camera, w, h, params)
    if flow == "gt":
        if scene is None:
            raise InputError(f"--flow gt needs a scene directory with its exact flow, "
                             f"not {seq.name}")
        source = _gt_flow_fields(scene, names, (h, w), cfg.border)
    else:
        source = flow_fields(frames, cfg, model, backend, guard=guard)
    mask_dir = None
    if score:
        if gt_masks is None and scene is None:
            raise InputError(f"no ground-truth masks for {seq.name} (give --gt-masks, or "
                             f"drop --json)")
        mask_dir = Path(gt_masks) if gt_masks is not None else scene / "masks"
        if not mask_dir.is_dir():
            raise InputError(f"no ground-truth masks: {mask_dir} is not a directory "
                           f"(give --gt-masks)")
    sp = scene_params_from_camera(cam) if score else None
    if sp is not None and (sp.width, sp.height) != (w, h):
        sp = None
    result = ObstacleScore() if score else None
    written, overlays, motion = [], [], []
    n = 0
    out = Path(out) if out is not None else None
    hardware = []
    if model == "hdl":
        source = _hdl_detection(source, camera, backend, bar, hardware, params)
    for item in source:
        if model == "hdl":
            idx, valid, fr = item
        else:
            idx, flow_px, valid = item
            v = flow_px[..., 1]
            fr = det.step(quantise_flow(v) if kind == "fixed" else v, valid)
        name = names[idx]
        stem = Path(name).stem
        if out is not None:
            mp = out / "masks" / f"{stem}.png"
            op = out / "overlays" / f"{stem}.png"
            ov = _overlay(frames[idx], fr.mask)
            try:
                save_grey_png(mp, np.where(fr.mask, 255, 0).astype(np.uint8))
                save_rgb_png(op, ov)
            except OSError as exc:
                raise InputError(f"cannot write to {out}: {exc}") from None
            written += [mp, op]
            if len(overlays) < ANIMATION_FRAMES:
                overlays.append(ov)
            motion.append((stem, fr.yaw_rad_per_frame, fr.speed_m_per_frame))
        if result is not None:
            score_frame(result, fr, valid, mask_dir, scene or Path(seq.name), stem, name, idx,
                        cam, camera, sp, (h, w))
        n += 1
        if bar is not None:
            bar.update(1)
    if out is not None and overlays:
        try:
            written.append(write_animation(out, overlays))
            _write_ego_motion(out / "ego_motion.csv", motion)
        except OSError as exc:
            raise InputError(f"cannot write to {out}: {exc}") from None
        written.append(out / "ego_motion.csv")
    return {"frames": n, "score": result, "written": written,
            "hardware": hardware[0] if hardware else None}


def _hdl_detection(source, camera, backend, bar, hardware, params=None):
    """The obstacle pipeline's hardware on the whole sequence (checked against the
    integer model: a mismatch is an error); yields ``(index, valid, frame)`` and
    appends the simulation's statistics to ``hardware``."""
    from types import SimpleNamespace

    from ridgeflow.golden.obstacle.model import IntegerObstacleModel
    from ridgeflow.sim.harness.obstacle_run import run_obstacles_hdl

    items = [(idx, quantise_flow(flow_px[..., 1]), valid) for idx, flow_px, valid in source]
    if not items:
        return
    if bar is not None:
        bar.set_postfix_str(f"obstacle pipeline ({backend})")
    h, w = items[0][1].shape
    try:
        result, got = run_obstacles_hdl([(v, ok) for _, v, ok in items], camera, params,
                                        backend=backend)
    except ValueError as exc:
        raise InputError(f"obstacle pipeline: {exc}") from None
    if result["mismatches"]:
        raise InputError(f"the {backend} simulation of the obstacle pipeline disagrees with the "
                       f"integer model ({result['mismatches']} mismatches, first: "
                       f"{result['first_mismatches'][:1]})")
    hardware.append({k: result[k] for k in ("mismatches", "pixels_per_clock",
                                            "input_stall_cycles", "cycles", "frames")})
    model = IntegerObstacleModel(camera, w, h, params)
    for (idx, _, valid), g in zip(items, got):
        yield idx, valid, SimpleNamespace(mask=g["mask"], yaw_rad_per_frame=model.yaw_of(g["rho"]),
                                          speed_m_per_frame=model.speed_of(g["speed_k"]))


def score_frame(result, fr, valid, mask_dir, scene, stem, name, idx, cam, camera, params, shape):
    """Score one frame's result ``fr`` (``mask``, ``yaw_rad_per_frame``) into
    ``result`` (an :class:`~ridgeflow.golden.obstacle.metrics.ObstacleScore`)
    against the scene's ground truth (:func:`frame_truth`)."""
    truth = frame_truth(valid, mask_dir, scene, stem, name, idx, cam, camera, params, shape)
    score_against(result, fr.mask, valid, truth, fr.yaw_rad_per_frame)
    return truth


def frame_truth(valid, mask_dir, scene, stem, name, idx, cam, camera, params, shape) -> dict:
    """The ground truth of one frame: ``gt`` (the mask in ``mask_dir``), the
    ``instances`` and ``floor`` from the rebuilt scene ``params`` (or the mask's
    components), the ``detectable`` pixels from the exact flow
    ``scene/flow/<stem>.flo`` (None without it), the true ``yaw`` (None when
    camera.json has none), ``obstacles`` (how many boxes the scene lists: the
    rebuilt scene's, else the length of camera.json's ``obstacles``, else
    None) and ``tracked`` (whether ``instances`` are the scene's boxes, the
    same label for the same box in every frame)."""
    mp = mask_dir / f"{stem}.png"
    if not mp.is_file():
        mp = mask_dir / name
    if not mp.is_file():
        raise InputError(f"no ground-truth mask for frame {name} in {mask_dir}")
    try:
        gt = load_grey(mp) > 127
    except (ValueError, OSError) as exc:
        raise InputError(str(exc)) from None
    if gt.shape != shape:
        raise InputError(f"ground-truth mask {mp} is {gt.shape[1]}x{gt.shape[0]}, the frames "
                       f"are {shape[1]}x{shape[0]}")
    speed, yaw = motion_at(cam, idx)
    labels = scene_labels(params, idx) if params is not None and idx < params.frames else None
    listed = cam.get("obstacles")
    obstacles = len(listed) if isinstance(listed, list) else None
    tracked = labels is not None and np.array_equal(labels >= LABEL_BOX0, gt)
    if tracked:
        instances = np.where(gt, labels - LABEL_BOX0 + 1, 0)
        floor = labels == LABEL_FLOOR
        obstacles = len(params.boxes)
    else:
        instances = connected_instances(gt)
        floor = ~gt & (camera.s_rows(shape[0])[:, None] > 0)
    exact = scene / "flow" / f"{stem}.flo"
    detectable = None
    if exact.is_file():
        try:
            ev = read_flo(exact)[..., 1]
        except (ValueError, OSError) as exc:
            raise InputError(str(exc)) from None
        if ev.shape == shape:
            detectable = detectable_mask(ev, camera, speed, yaw)
    return {"gt": gt, "floor": floor, "instances": instances, "detectable": detectable,
            "yaw": yaw if "yaw_rad_per_frame" in cam else None,
            "obstacles": obstacles, "tracked": tracked}


def score_against(result, mask, valid, truth, yaw_estimate=None, sequence=None, frame=None):
    """Add one frame's ``mask`` to ``result`` against ``truth`` (:func:`frame_truth`),
    as frame ``frame`` of ``sequence`` (defaults: :meth:`ObstacleScore.add`'s)."""
    result.add(mask, truth["gt"], valid, truth["floor"], truth["instances"],
               truth["detectable"], yaw_estimate, truth["yaw"], sequence=sequence,
               frame=frame, obstacles=truth["obstacles"], tracked=truth["tracked"])


def obstacles(directory, camera=None, out=None, json_out=False, gt_masks=None,
              model="fixed", config="paper", backend="pysim", flow="estimated",
              quiet=False, resize=None, max_frames=None,
              params: ObstacleParams | None = None) -> dict:
    """Run the sub-command; returns the JSON result (scores only with ``json_out``)."""
    if out is None and not json_out:
        raise InputError("nothing to do: give --out OUTDIR and/or --json")
    cfg = config_or_error(config)
    minimum = min_frame_size(cfg, params, model)
    size = _parse_size(resize)
    if size is not None:
        check_frame_size(size, minimum, f"--resize {resize}")
    inputs = [directory, camera, gt_masks]
    if out is not None:
        check_not_input(out, inputs)
    seqs = open_inputs(directory, camera, resize, max_frames)   # input errors before any bar
    for q in seqs:
        h, w = q.frames[0].shape
        check_frame_size((w, h), minimum, f"the frames of {q.name} ({w}x{h})")
        check_flow_size(q.frames, cfg, model, f"the frames of {q.name}")  # hdl: the largest
    path = Path(directory)
    many = len(seqs) > 1 or (path.is_dir() and seqs[0].scene is not None
                             and path.resolve() != seqs[0].scene.resolve())
    if flow == "gt":
        total = sum(len(q.frames) for q in seqs)
    else:
        total = sum(max(0, len(q.frames) - cfg.frames_needed + 1) for q in seqs)
    bar = tqdm(total=total, unit="frame", desc="obstacles", file=sys.stderr,
               disable=quiet or total < 2, leave=False)
    overall = ObstacleScore() if json_out else None
    per_scene = {}
    frames = 0
    hw = []
    motion = {}
    guard = RangeGuard(cfg)
    try:
        for q in seqs:
            sub_out = None if out is None else (Path(out) / q.name if many else Path(out))
            sub_gt = None
            if gt_masks is not None:
                sub_gt = Path(gt_masks) / q.name if many else Path(gt_masks)
            r = detect_scene(q, model, config, backend, flow, sub_out, sub_gt, json_out, bar,
                             params, guard)
            frames += r["frames"]
            if r["hardware"] is not None:
                hw.append(r["hardware"])
            if overall is not None:
                overall.merge(r["score"])
                per_scene[q.name] = {k: v for k, v in r["score"].result().items()
                                     if k in KEYS or k in COUNT_KEYS}
    finally:
        bar.close()
    guard.warn(RESIZE_ADVICE)
    result = {"frames": frames, "scenes": [q.name for q in seqs], "model": model,
              "flow": flow, "config": cfg.name,
              "obstacle_model": {"float": "float", "hdl": "hdl"}.get(model, "fixed"),
              **guard.report()}
    if hw:      # the obstacle pipeline's simulations, all scenes together
        result["hardware"] = {
            "backend": backend, "mismatches": sum(h["mismatches"] for h in hw),
            "frames": sum(h["frames"] for h in hw), "cycles": sum(h["cycles"] for h in hw),
            "input_stall_cycles": sum(h["input_stall_cycles"] for h in hw),
            "pixels_per_clock": min(h["pixels_per_clock"] for h in hw)}
    if overall is not None:
        result = {**overall.result(), **result, "per_scene": per_scene}
    return result
