"""The obstacle detector on the scene families' fixed seed sets, scored (``ridgeflow obstacle-bench``).

For every family (:mod:`ridgeflow.golden.obstacle.families`) and every seed
of a set (``--seed-set``: ``held-out``, the default, or ``tuning``), the
scene is rendered once into a cache (``--cache``, default
``$RIDGEFLOW_CACHE_DIR/obstacle-bench``, else ``build/obstacle-bench``: ``scenes/<family>-<seed>/`` as ``ridgeflow scene``
writes it, re-rendered only when its parameters change; ``--size``,
``--frames`` and ``--supersample`` draw smaller scenes, into their own
sub-directory), the flow core's
fixed-point flow of each configuration (``--config``, repeatable; default
``paper`` and ``improved``) is computed once (cached as
``flow/<config>/<scene>.npz`` with a digest of the frames), and the
integer obstacle model (``--obstacle-model fixed``, the hardware's
contract; or ``float``) detects the obstacles with the default parameters or
those of ``--param NAME=VALUE`` (repeatable; any field of
:class:`~ridgeflow.golden.obstacle.model.ObstacleParams`), starting from the
constant-threshold detector with ``--old-design``.  ``--flow gt``
uses each scene's exact flow instead (quantised to s4.8, every frame).

The scores are those of ``ridgeflow obstacles --json``
(:mod:`ridgeflow.golden.obstacle.metrics`: ``precision``,
``object_recall``, ``steady_object_recall``, ``track_recall``,
``detection_delay_frames``, ``floor_fp_rate``, ``recall`` (pixel recall),
``iou``, ``yaw_error_rad_per_frame``, and the counts ``instances``,
``instances_found``, ``object_frames``, ``object_frames_found``, ``tracks``,
``tracks_detected``, ``tracks_never_detected``, ``frames_scored``; a ratio
without a denominator is ``null``), printed as one JSON object: per
configuration ``overall`` (every scene), ``no_obstacle`` (the scenes without
obstacles: their floor false positives), ``per_family``, ``per_scene`` and
``per_frame`` (every scene's ``k``-th flow field together, ``frame`` = ``k``
= 0 for a sequence's first scored frame: the detector's history and the vote
fill over the first frames; the keys of frames apart from their sequences,
:data:`~ridgeflow.golden.obstacle.metrics.FRAME_KEYS`, and ``instances``,
``instances_found``), and whether the issue's targets hold (``targets``:
precision >= 0.90, object recall >= 0.90, floor false positives <= 0.3 %
overall and on the scenes without obstacles; ``null`` for a figure without
a value).  Each scene of a set has 22 frames, 16 flow fields
(:data:`~ridgeflow.golden.obstacle.families.SCENE_FRAMES`).  It is a
benchmark, not a timed test: the first run renders the 64 scenes of a set
and computes their flow (about a minute each on one core of this machine),
later runs only detect.

``--ceiling 0.5,0.25,...`` (``ceiling=``) adds, per configuration,
``candidate_ceiling``: for each ratio, the scores of the *candidates* (before
the spatial and temporal smoothing) that a threshold ``r / D > ratio`` would
give (:meth:`~ridgeflow.golden.obstacle.model.ObstacleFrame.candidates_at`;
0.5 is the design's threshold).  A smoothing that only removes candidates (an
erosion) finds no obstacle pixel they lack, so their object recall at a ratio
bounds what it can reach, and their floor false positives say what it would
have to remove; the design's majority (340 of the 561 pixels of a 17x33 window) also
fills gaps between candidates, so for it the bound is a guide, not a limit.
A diagnostic of what the flow core's output gives the detector, not a
detector.

``--param prefilter_taps=1,1,1,2,1,1,1`` sets the detector's pre-filter of
``v`` (:mod:`ridgeflow.golden.obstacle.prefilter`; ``1`` for none).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ridgeflow.golden.flow.model import FlowModel, interior_mask
from ridgeflow.golden.io.flo import read_flo, unknown_mask
from ridgeflow.golden.io.images import list_frames, load_grey
from ridgeflow.golden.obstacle.families import (FAMILIES, SEED_SETS, draw_scene, scene_name,
                                                seed_set as family_seeds)
from ridgeflow.golden.obstacle.metrics import (COUNT_KEYS, FRAME_KEYS, KEYS, ObstacleScore,
                                               scene_params_from_camera)
from ridgeflow.golden.obstacle.model import (Camera, ObstacleParams, obstacle_model,
                                             quantise_flow)
from ridgeflow.golden.obstacle.oracle_ground import OracleGroundDetector
from ridgeflow.golden.obstacle.prefilter import parse_prefilter
from ridgeflow.golden.obstacle.scene import camera_info, write_scene

from ridgeflow.sim.harness.cache_dir import cache_dir
from ridgeflow.sim.errors import InputError
from ridgeflow.sim.flow_source import config_or_error
from ridgeflow.sim.obstacles import frame_truth, score_against

__all__ = ["TARGETS", "GROUNDS", "parse_params", "parse_ceiling", "check_seed_set",
           "ensure_scene", "flow_cache", "detect_and_score",
           "obstacle_benchmark"]

#: The detector's targets (on the held-out seeds).
TARGETS = {"precision": 0.90, "object_recall": 0.90, "floor_fp_rate": 0.003,
           "no_obstacle_floor_fp_rate": 0.003}
#: ``--ground``: the detector's own ground model, or one fitted to the ground truth's floor.
GROUNDS = ("detector", "oracle")
_SCORE_KEYS = KEYS + COUNT_KEYS
_FRAME_SCORE_KEYS = FRAME_KEYS + ("instances", "instances_found")


def parse_params(items, old_design=False) -> ObstacleParams:
    """:class:`ObstacleParams` (or :meth:`ObstacleParams.old_design`) with
    ``NAME=VALUE`` overrides (typed like the field)."""
    fields = {f.name: f for f in dataclasses.fields(ObstacleParams)}
    base = ObstacleParams.old_design() if old_design else ObstacleParams()
    changes = {}
    for item in items or ():
        name, sep, text = item.partition("=")
        if not sep or name not in fields:
            raise InputError(f"--param expects NAME=VALUE with NAME one of "
                             f"{', '.join(fields)}, not {item!r}")
        kind = type(getattr(base, name))
        if name == "prefilter_taps":
            try:
                changes[name] = parse_prefilter(text)
            except ValueError as exc:
                raise InputError(f"--param {name}: {exc}") from None
            continue
        try:
            changes[name] = kind(text) if kind is not bool else text.lower() in ("1", "true")
        except ValueError:
            raise InputError(f"--param {name}: {text!r} is not a {kind.__name__}") from None
    try:
        return dataclasses.replace(base, **changes)
    except ValueError as exc:
        raise InputError(f"--param: {exc}") from None


def ensure_scene(directory: Path, params) -> Path:
    """Render the scene into ``directory`` unless it holds it already (same camera.json)."""
    info = json.loads(json.dumps(camera_info(params)))
    cam = directory / "camera.json"
    if cam.is_file() and len(list_frames(directory)) == params.frames:
        try:
            if json.loads(cam.read_text()) == info:
                return directory
        except (OSError, ValueError):
            pass
    try:
        write_scene(directory, params)
    except OSError as exc:
        raise InputError(f"cannot write scene to {directory}: {exc}") from None
    return directory


def _digest(frames) -> str:
    h = hashlib.sha1()
    for f in frames:
        h.update(np.ascontiguousarray(f).tobytes())
    return h.hexdigest()


def flow_cache(scene: Path, frames, config: str, cache: Path):
    """``[(centre index, v s4.8 int16 (H, W), valid (H, W))]``: the fixed-point flow
    core's ``v``, from ``cache/flow/<config>/<scene>.npz`` when its frames match."""
    cfg = config_or_error(config)
    sub = "" if scene.parent.name == "scenes" else scene.parent.name + "-"
    path = cache / "flow" / cfg.name / f"{sub}{scene.name}.npz"
    digest = _digest(frames)
    if path.is_file():
        try:
            with np.load(path) as z:
                if str(z["digest"]) == digest:
                    return [(int(c), v, ok) for c, v, ok in zip(z["centres"], z["v"], z["valid"])]
        except (OSError, ValueError, KeyError):
            pass
    out = []
    for centre, st in FlowModel(cfg, "fixed").run(frames):
        out.append((int(centre), st.flow[..., 1].astype(np.int16), st.valid.copy()))
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, digest=digest, centres=np.array([c for c, _, _ in out]),
                        v=np.array([v for _, v, _ in out]),
                        valid=np.array([ok for _, _, ok in out]))
    return out


def _gt_fields(scene: Path, names, shape, border):
    valid0 = interior_mask(shape, border)
    out = []
    for i, name in enumerate(names):
        flow = read_flo(scene / "flow" / (Path(name).stem + ".flo"))
        bad = unknown_mask(flow)
        out.append((i, quantise_flow(np.where(bad, 0, flow[..., 1])), valid0 & ~bad))
    return out


def detect_and_score(scene: Path, fields, names, frames, params: ObstacleParams,
                     kind="fixed", ceiling=(), ground="detector"):
    """Run the obstacle model over ``fields`` (``(index, v s4.8, valid)``) of one
    scene directory and score every frame against its ground truth.  Returns the
    :class:`ObstacleScore` of the masks, one of the candidates per ratio of
    ``ceiling`` (a dict, empty without), and the masks' score of each flow field
    apart, in the sequence's order (a list: the first is its first scored frame).  ``ground="oracle"`` runs
    :class:`~ridgeflow.golden.obstacle.oracle_ground.OracleGroundDetector`
    instead (told the ground truth's obstacle pixels; ``kind`` is not used)."""
    if ground not in GROUNDS:
        raise InputError(f"unknown ground model {ground!r} (known: {', '.join(GROUNDS)})")
    cam = json.loads((scene / "camera.json").read_text())
    camera = Camera.from_dict(cam)
    h, w = frames[0].shape
    if ground == "oracle":
        det = OracleGroundDetector(camera, w, h, params)
    else:
        det = obstacle_model(kind, camera, w, h, params)
    sp = scene_params_from_camera(cam)
    score = ObstacleScore()
    bounds = {ratio: ObstacleScore() for ratio in ceiling}
    by_position = []
    sequence = f"{scene.parent.name}/{scene.name}"
    for k, (idx, v, valid) in enumerate(fields):
        name = names[idx]
        truth = frame_truth(valid, scene / "masks", scene, Path(name).stem, name, idx, cam,
                            camera, sp, (h, w))
        if ground == "oracle":
            fr = det.step(v.astype(np.float64) / 256, valid, truth["gt"])
        else:
            fr = det.step(v.astype(np.int64) if kind == "fixed"
                          else v.astype(np.float64) / 256, valid)
        frame_score = ObstacleScore()
        score_against(frame_score, fr.mask, valid, truth, fr.yaw_rad_per_frame, sequence, k)
        score.merge(frame_score)
        by_position.append(frame_score)
        for ratio, bound in bounds.items():
            score_against(bound, fr.candidates_at(ratio, valid), valid, truth, None, sequence, k)
    return score, bounds, by_position


def parse_ceiling(text) -> tuple[float, ...]:
    """``--ceiling``: ratios separated by commas, each in (0, 4]."""
    ratios = []
    for part in str(text).split(","):
        try:
            ratio = float(part)
        except ValueError:
            ratio = None
        if ratio is None or not 0 < ratio <= 4:
            raise InputError(f"--ceiling expects ratios in (0, 4] separated by commas, not "
                             f"{text!r}")
        ratios.append(ratio)
    return tuple(dict.fromkeys(ratios))


def _summary(score: ObstacleScore, keys=_SCORE_KEYS) -> dict:
    r = score.result()
    return {k: r[k] for k in keys}


def _at_least(value, target):
    return None if value is None else value >= target


def _at_most(value, target):
    return None if value is None else value <= target


def _targets(overall: dict, empty: dict | None) -> dict:
    """Each target: met (True), missed (False) or no value to judge (None); ``all``:
    every one met."""
    met = {
        "precision": _at_least(overall["precision"], TARGETS["precision"]),
        "object_recall": _at_least(overall["object_recall"], TARGETS["object_recall"]),
        "floor_fp_rate": _at_most(overall["floor_fp_rate"], TARGETS["floor_fp_rate"]),
    }
    if empty is not None:
        met["no_obstacle_floor_fp_rate"] = _at_most(empty["floor_fp_rate"],
                                                    TARGETS["no_obstacle_floor_fp_rate"])
    met["all"] = all(v is True for v in met.values())
    return met


def check_seed_set(seed_set, families=None) -> list[str]:
    """The scene families to run (``families``, default all of them), each checked, for
    a seed set ``seed_set``; an :class:`InputError` names an unknown one."""
    if seed_set not in SEED_SETS:
        raise InputError(f"unknown seed set {seed_set!r}; choose from {', '.join(SEED_SETS)}")
    families = list(families) if families else list(FAMILIES)
    for f in families:
        if f not in FAMILIES:
            raise InputError(f"unknown scene family {f!r}; choose from {', '.join(FAMILIES)}")
    return families


def obstacle_benchmark(seed_set="held-out", families=None, configs=("paper", "improved"),
                       flow="estimated", cache=None, params=(),
                       obstacle_model_kind="fixed", seeds=None, quiet=False,
                       old_design=False, size=(320, 240), frames=None,
                       supersample=None, ceiling=(), ground="detector") -> dict:
    """Run the benchmark (see the module docstring); returns the JSON object."""
    families = check_seed_set(seed_set, families)
    chosen = tuple(seeds) if seeds else None
    if obstacle_model_kind not in ("fixed", "float"):
        raise InputError(f"unknown obstacle model {obstacle_model_kind!r} (known: fixed, float)")
    if ground not in GROUNDS:
        raise InputError(f"unknown ground model {ground!r} (known: {', '.join(GROUNDS)})")
    if flow not in ("estimated", "gt"):
        raise InputError(f"unknown flow source {flow!r} (known: estimated, gt)")
    configs = ["gt"] if flow == "gt" else [config_or_error(c).name for c in configs]
    p = parse_params(params, old_design) if not isinstance(params, ObstacleParams) else params
    ceiling = tuple(ceiling)
    if ceiling and not p.sky_fit:
        raise InputError("--ceiling needs the noise-tied design (sky_fit): the old design "
                         "thresholds its rows without floor by another rule")
    cache = cache_dir("obstacle-bench") if cache is None else Path(cache)
    if not frames and frames is not None:
        raise InputError("--frames must be at least 1")
    jobs = [(f, s) for f in families for s in family_seeds(seed_set, f)
            if chosen is None or s in chosen]
    t0 = time.perf_counter()
    per = {c: {} for c in configs}
    bar = tqdm(jobs, desc="obstacle-bench", unit="scene", file=sys.stderr, disable=quiet,
               leave=False)
    try:
        for fam, seed in bar:
            name = scene_name(fam, seed)
            bar.set_postfix_str(name)
            sp = draw_scene(fam, seed, width=size[0], height=size[1], frames=frames,
                            supersample=supersample)
            sub = "scenes" if tuple(size) == (320, 240) and frames is None \
                and supersample is None else f"scenes-{size[0]}x{size[1]}-{frames}-{supersample}"
            scene = ensure_scene(cache / sub / name, sp)
            paths = list_frames(scene)
            images = [load_grey(x) for x in paths]
            names = [x.name for x in paths]
            for c in configs:
                if c == "gt":
                    border = config_or_error("paper").border
                    fields = _gt_fields(scene, names, images[0].shape, border)
                else:
                    fields = flow_cache(scene, images, c, cache)
                score, bounds, by_position = detect_and_score(
                    scene, fields, names, images, p, obstacle_model_kind, ceiling, ground)
                per[c][name] = (fam, len(sp.boxes) == 0, score, bounds, by_position)
    finally:
        bar.close()
    result = {
        "size": list(size), "seed_set": seed_set, "seeds": {f: [s for g, s in jobs if g == f] for f in families},
        "families": families, "flow": flow,
        "obstacle_model": obstacle_model_kind if ground == "detector" else None,
        "ground": ground,
        "params": dataclasses.asdict(p), "targets": dict(TARGETS), "configs": {},
    }
    for c in configs:
        overall, empty = ObstacleScore(), ObstacleScore()
        fams = {f: ObstacleScore() for f in families}
        any_empty = False
        bound_all = {ratio: ObstacleScore() for ratio in ceiling}
        positions: list[ObstacleScore] = []
        for name, (fam, no_obstacle, score, bounds, by_position) in per[c].items():
            for ratio, bound in bounds.items():
                bound_all[ratio].merge(bound)
            for k, frame_score in enumerate(by_position):
                if k == len(positions):
                    positions.append(ObstacleScore())
                positions[k].merge(frame_score)
            overall.merge(score)
            fams[fam].merge(score)
            if no_obstacle:
                empty.merge(score)
                any_empty = True
        o = _summary(overall)
        e = _summary(empty) if any_empty else None
        result["configs"][c] = {
            "overall": o, "no_obstacle": e,
            "per_family": {f: _summary(s) for f, s in fams.items()},
            "per_scene": {n: _summary(s) for n, (_, _, s, _, _) in per[c].items()},
            "per_frame": [{"frame": k, **_summary(s, _FRAME_SCORE_KEYS)}
                          for k, s in enumerate(positions)],
            "targets_met": _targets(o, e),
        }
        if ceiling:
            result["configs"][c]["candidate_ceiling"] = [
                {"ratio": ratio, **_summary(bound)} for ratio, bound in bound_all.items()]
    result["wall_seconds"] = round(time.perf_counter() - t0, 1)
    return result
