"""Obstacle masks from the flow of scene directories, written and scored (``ridgeflow obstacles``).

DIR is one scene directory (``frameNNNN.png`` and ``camera.json``, as
```ridgeflow scene``` writes it) or a directory of such scene directories.  The
flow comes from ``--model`` (``float`` flow -> the float obstacle model;
``fixed`` -> the integer obstacle model; ``hdl`` -> the flow core and the
obstacle pipeline simulated in Amaranth's simulator or Verilator,
``--backend``, each checked bit for bit against its integer model) or, with
``--flow gt``, from
the scene's exact flow (``DIR/flow/*.flo``; quantised to the flow core's s4.8
for the integer model; valid = all but the flow core's border).

``--out OUTDIR`` writes ``OUTDIR/masks/<frame>.png`` (255 = obstacle) and
``OUTDIR/overlays/<frame>.png`` (the mask in red over the frame) for every
frame with a result; for a directory of scenes, under ``OUTDIR/<scene>/``.
``--json`` scores against the ground-truth masks (``--gt-masks``, default each
scene's ``masks/``) with :mod:`ridgeflow.golden.obstacle.metrics` and prints one JSON
object.  At least one of ``--out`` and ``--json`` is required.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ridgeflow.golden.io.flo import read_flo, unknown_mask
from ridgeflow.golden.io.images import list_frames, load_grey, save_grey_png, save_rgb_png
from ridgeflow.golden.flow.model import interior_mask
from ridgeflow.golden.obstacle.model import Camera, obstacle_model, quantise_flow
from ridgeflow.golden.obstacle.metrics import (KEYS, ObstacleScore, connected_instances,
                                     detectable_mask, motion_at, scene_labels,
                                     scene_params_from_camera)
from ridgeflow.golden.obstacle.scene import LABEL_BOX0, LABEL_FLOOR

from ridgeflow.sim.errors import InputError
from ridgeflow.sim.flow_source import config_or_error, flow_fields

__all__ = ["find_scenes", "detect_scene", "obstacles"]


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


def _read_camera(path: Path) -> tuple[Camera, dict]:
    if not path.is_file():
        raise InputError(f"no camera parameters: {path} does not exist (give --camera)")
    try:
        with open(path) as f:
            d = json.load(f)
        if not isinstance(d, dict):
            raise ValueError("expected a JSON object")
        return Camera.from_dict(d), d
    except (ValueError, OSError) as exc:
        raise InputError(f"bad camera parameters in {path}: {exc}") from None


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


def detect_scene(scene: Path, camera_path=None, model="fixed", config="paper",
                 backend="pysim", flow="estimated", out=None, gt_masks=None,
                 score=False, bar=None) -> dict:
    """Detect obstacles in one scene; write outputs and/or score.

    Returns ``{"frames": n, "score": ObstacleScore or None, "written": [...]}``.
    """
    cfg = config_or_error(config)
    cam_path = Path(camera_path) if camera_path is not None else scene / "camera.json"
    camera, cam = _read_camera(cam_path)
    frames, names = _load_frames(scene)
    h, w = frames[0].shape
    if "width" in cam and "height" in cam and (cam["width"], cam["height"]) != (w, h):
        raise InputError(f"{cam_path} is for {cam['width']}x{cam['height']} images, the frames "
                       f"of {scene} are {w}x{h}")
    kind = "float" if model == "float" else "fixed"
    det = obstacle_model(kind, camera, w, h)
    if flow == "gt":
        source = _gt_flow_fields(scene, names, (h, w), cfg.border)
    else:
        source = flow_fields(frames, cfg, model, backend)
    mask_dir = None
    if score:
        mask_dir = Path(gt_masks) if gt_masks is not None else scene / "masks"
        if not mask_dir.is_dir():
            raise InputError(f"no ground-truth masks: {mask_dir} is not a directory "
                           f"(give --gt-masks)")
    params = scene_params_from_camera(cam) if score else None
    if params is not None and (params.width, params.height) != (w, h):
        params = None
    result = ObstacleScore() if score else None
    written = []
    n = 0
    out = Path(out) if out is not None else None
    hardware = []
    if model == "hdl":
        source = _hdl_detection(source, camera, backend, bar, hardware)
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
            try:
                save_grey_png(mp, np.where(fr.mask, 255, 0).astype(np.uint8))
                save_rgb_png(op, _overlay(frames[idx], fr.mask))
            except OSError as exc:
                raise InputError(f"cannot write to {out}: {exc}") from None
            written += [mp, op]
        if result is not None:
            _score_frame(result, fr, valid, mask_dir, scene, stem, name, idx, cam, camera,
                         params, (h, w))
        n += 1
        if bar is not None:
            bar.update(1)
    return {"frames": n, "score": result, "written": written,
            "hardware": hardware[0] if hardware else None}


def _hdl_detection(source, camera, backend, bar, hardware):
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
        result, got = run_obstacles_hdl([(v, ok) for _, v, ok in items], camera,
                                        backend=backend)
    except ValueError as exc:
        raise InputError(f"obstacle pipeline: {exc}") from None
    if result["mismatches"]:
        raise InputError(f"the {backend} simulation of the obstacle pipeline disagrees with the "
                       f"integer model ({result['mismatches']} mismatches, first: "
                       f"{result['first_mismatches'][:1]})")
    hardware.append({k: result[k] for k in ("mismatches", "pixels_per_clock",
                                            "input_stall_cycles", "cycles", "frames")})
    model = IntegerObstacleModel(camera, w, h)
    for (idx, _, valid), g in zip(items, got):
        yield idx, valid, SimpleNamespace(mask=g["mask"], yaw_rad_per_frame=model.yaw_of(g["rho"]),
                                          speed_m_per_frame=model.speed_of(g["speed_k"]))


def _score_frame(result, fr, valid, mask_dir, scene, stem, name, idx, cam, camera, params, shape):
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
    if labels is not None and np.array_equal(labels >= LABEL_BOX0, gt):
        instances = np.where(gt, labels - LABEL_BOX0 + 1, 0)
        floor = labels == LABEL_FLOOR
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
    has_yaw = "yaw_rad_per_frame" in cam
    result.add(fr.mask, gt, valid, floor, instances, detectable,
               fr.yaw_rad_per_frame, yaw if has_yaw else None)


def obstacles(directory, camera=None, out=None, json_out=False, gt_masks=None,
              model="fixed", config="paper", backend="pysim", flow="estimated",
              quiet=False) -> dict:
    """Run the sub-command; returns the JSON result (scores only with ``json_out``)."""
    if out is None and not json_out:
        raise InputError("nothing to do: give --out OUTDIR and/or --json")
    scenes = find_scenes(directory)
    many = len(scenes) > 1 or Path(directory).resolve() != scenes[0].resolve()
    cfg = config_or_error(config)
    for s in scenes:                 # the common input errors, before any progress bar
        _, cam = _read_camera(Path(camera) if camera is not None else s / "camera.json")
        first = list_frames(s)[0]
        try:
            h, w = load_grey(first).shape
        except (ValueError, OSError) as exc:
            raise InputError(str(exc)) from None
        if "width" in cam and "height" in cam and (cam["width"], cam["height"]) != (w, h):
            raise InputError(f"the camera parameters are for {cam['width']}x{cam['height']} "
                           f"images, the frames of {s} are {w}x{h}")
    total = sum(len(list_frames(s)) for s in scenes)
    if flow != "gt":
        total = sum(max(0, len(list_frames(s)) - cfg.frames_needed + 1) for s in scenes)
    bar = tqdm(total=total, unit="frame", desc="obstacles", file=sys.stderr,
               disable=quiet or total < 2, leave=False)
    overall = ObstacleScore() if json_out else None
    per_scene = {}
    frames = 0
    hw = []
    try:
        for s in scenes:
            sub_out = None if out is None else (Path(out) / s.name if many else Path(out))
            sub_gt = None
            if gt_masks is not None:
                sub_gt = Path(gt_masks) / s.name if many else Path(gt_masks)
            r = detect_scene(s, camera, model, config, backend, flow, sub_out, sub_gt,
                             json_out, bar)
            frames += r["frames"]
            if r["hardware"] is not None:
                hw.append(r["hardware"])
            if overall is not None:
                overall.merge(r["score"])
                per_scene[s.name] = {k: v for k, v in r["score"].result().items()
                                     if k in KEYS or k in ("instances", "frames_scored")}
    finally:
        bar.close()
    result = {"frames": frames, "scenes": [s.name for s in scenes], "model": model,
              "flow": flow, "config": cfg.name,
              "obstacle_model": {"float": "float", "hdl": "hdl"}.get(model, "fixed")}
    if hw:      # the obstacle pipeline's simulations, all scenes together
        result["hardware"] = {
            "backend": backend, "mismatches": sum(h["mismatches"] for h in hw),
            "frames": sum(h["frames"] for h in hw), "cycles": sum(h["cycles"] for h in hw),
            "input_stall_cycles": sum(h["input_stall_cycles"] for h in hw),
            "pixels_per_clock": min(h["pixels_per_clock"] for h in hw)}
    if overall is not None:
        result = {**overall.result(), **result, "per_scene": per_scene}
    return result
