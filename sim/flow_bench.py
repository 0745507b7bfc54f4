"""The flow core against the scene families' exact flow (``ridgeflow flow-bench``).

For every family (:mod:`ridgeflow.golden.obstacle.families`) and every seed
of a set (``--seed-set``: ``tuning`` or ``held-out``; the same scenes as
``ridgeflow obstacle-bench``, rendered into the same cache, ``--cache``,
default ``build/obstacle-bench``, re-rendered only when their parameters
change), each flow configuration (``--config``, repeatable: a named
configuration or a candidate of ``ridgeflow sweep``; default
:data:`DEFAULT_CONFIGS`: every named configuration, then ``improved_t5``) runs through the integer model (``--model fixed``,
the hardware's contract) or the float reference (``--model float``) over the
whole sequence, and its flow fields are compared with the exact flow of their
centre frames (``flow/frameNNNN.flo``, :func:`ridgeflow.golden.obstacle.scene.motion_field`).
Every configuration of a run is scored on the same frames: the centre frames
that all of them give a flow field (``centres``, per scene: the frames
``n // 2 .. F - 1 - n // 2`` for ``F`` frames and the largest ``n =
frames_needed`` of the run; 12-frame scenes and a 9-frame configuration:
frames 4..7), so adding a configuration with a longer window to a run scores
the others on fewer frames.

Scored pixels: those the core flags valid, at least :data:`BORDER` (8) pixels
from every edge (the border ``ridgeflow eval`` excludes), with a known exact flow.
Classes: floor and obstacle pixels by the scene's labels
(:func:`ridgeflow.golden.obstacle.scene.pixel_geometry` of the centre frame),
and ``floor_slow``, the floor pixels whose exact flow is at most
:data:`SLOW_PX` (1 px/frame) long: the rows near the bottom of a scene move
by up to 5 px/frame, beyond what a single-scale derivative core measures
(it underestimates them by a bias that grows with the motion), so the floor's
errors there are the core's range, and ``floor_slow`` shows its noise.
Everything else (sky, background, far wall) counts only in ``all``.

Printed per configuration, for ``overall`` (every scene's pixels pooled) and
``per_family``:

- ``aae_deg``, ``epe_px``: mean angular error (Barron's, degrees) and mean
  end-point error (px/frame) over all scored pixels; ``pixels``;
- ``floor``, ``floor_slow`` and ``obstacle``: ``v_rms`` (root mean square of the error of
  ``v``, px/frame), ``v_p95`` (95th percentile of its absolute value,
  linear interpolation), ``epe_px`` and ``pixels``;
- ``centres``: the first and last centre frame scored in each scene (every
  family's scenes have the same number of frames);
- per configuration ``fields`` (flow fields scored), ``density`` (valid
  fraction of the interior), and ``memory_port`` (bytes per pixel at the
  frame stores' port, :func:`ridgeflow.golden.flow.memory_traffic.memory_port_bytes`).

Scenes run in a process pool (``--jobs``, default every core); the progress
bar is on stderr (``--quiet`` silences it).  The first run of a set renders its
64 scenes (about 4 s each on one core of this machine); each configuration then
takes about a second per scene.
"""

from __future__ import annotations

import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ridgeflow.golden.flow.config import CONFIGS, FlowConfig
from ridgeflow.golden.flow.memory_traffic import memory_port_bytes
from ridgeflow.golden.flow.metrics import angular_error_deg, endpoint_error
from ridgeflow.golden.flow.model import MODELS, FlowModel, interior_mask
from ridgeflow.golden.io.flo import read_flo, unknown_mask
from ridgeflow.golden.io.images import list_frames, load_grey
from ridgeflow.golden.obstacle.families import (FAMILIES, draw_scene, scene_name,
                                                seed_set as family_seeds)
from ridgeflow.golden.obstacle.metrics import scene_labels
from ridgeflow.golden.obstacle.scene import LABEL_BOX0, LABEL_FLOOR

from ridgeflow.sim.errors import InputError

__all__ = ["BORDER", "DEFAULT_CONFIGS", "CLASSES", "SLOW_PX", "resolve_config", "field_errors",
           "ErrorPool", "scene_errors", "flow_benchmark"]

#: Pixels excluded at every edge (as ``ridgeflow eval``).
BORDER = 8
#: Configurations benchmarked when none is given.
DEFAULT_CONFIGS = tuple(CONFIGS) + ("improved_t5",)
#: Pixel classes scored apart (besides ``all``).
CLASSES = ("floor", "floor_slow", "obstacle")
#: ``floor_slow``: floor pixels whose exact flow is at most this long (px/frame).
SLOW_PX = 1.0


def resolve_config(name: str) -> FlowConfig:
    """A named configuration (:data:`ridgeflow.golden.flow.config.CONFIGS`) or a
    candidate of ``ridgeflow sweep``; InputError listing both otherwise."""
    if name in CONFIGS:
        return CONFIGS[name]
    from ridgeflow.sim.sweep import CANDIDATES
    for cand, cfg, _ in CANDIDATES:
        if cand == name:
            return cfg
    known = list(CONFIGS) + [c for c, _, _ in CANDIDATES if c not in CONFIGS]
    raise InputError(f"unknown configuration {name!r} (known: {', '.join(known)})")


def field_errors(est, gt, valid, labels, border=BORDER) -> dict:
    """Errors of one flow field ``est`` (H, W, 2, px/frame) against ``gt``.

    Returns ``{"all": (angular error deg, end-point error, error of v),
    "floor": (...), "floor_slow": (...), "obstacle": (...)}``, each a tuple of
    1-D float64 arrays over the scored pixels of the class (``valid``,
    ``border`` pixels from the edges, known ``gt``; floor ``labels ==
    LABEL_FLOOR``, floor_slow those of them with ``|gt| <= SLOW_PX``, obstacle
    ``labels >= LABEL_BOX0``).
    """
    est = np.asarray(est, np.float64)
    gt = np.asarray(gt, np.float64)
    known = ~unknown_mask(gt)
    gt0 = np.where(known[..., None], gt, 0.0)
    scored = np.asarray(valid, bool) & interior_mask(est.shape[:2], border) & known
    aae = angular_error_deg(est, gt0)
    epe = endpoint_error(est, gt0)
    ev = est[..., 1] - gt0[..., 1]
    floor = scored & (labels == LABEL_FLOOR)
    masks = {"all": scored, "floor": floor,
             "floor_slow": floor & (np.hypot(gt0[..., 0], gt0[..., 1]) <= SLOW_PX),
             "obstacle": scored & (labels >= LABEL_BOX0)}
    return {k: (aae[m], epe[m], ev[m]) for k, m in masks.items()}


class ErrorPool:
    """Pooled errors of a group of flow fields; :meth:`result` gives the keys of
    the module doc.  Keeps sums for the means and, per class, every error of
    ``v`` (float32) for its percentile."""

    def __init__(self):
        self.n = 0
        self.aae_sum = self.epe_sum = 0.0
        self.cls = {k: {"n": 0, "epe_sum": 0.0, "sq_sum": 0.0, "ev": []} for k in CLASSES}

    def add(self, errors: dict):
        """One field's :func:`field_errors`."""
        aae, epe, _ = errors["all"]
        self.n += int(aae.size)
        self.aae_sum += float(np.sum(aae))
        self.epe_sum += float(np.sum(epe))
        for k in CLASSES:
            _, epe_k, ev = errors[k]
            c = self.cls[k]
            c["n"] += int(ev.size)
            c["epe_sum"] += float(np.sum(epe_k))
            c["sq_sum"] += float(np.sum(np.square(ev)))
            c["ev"].append(np.abs(ev).astype(np.float32))

    def merge(self, other: "ErrorPool"):
        self.n += other.n
        self.aae_sum += other.aae_sum
        self.epe_sum += other.epe_sum
        for k in CLASSES:
            a, b = self.cls[k], other.cls[k]
            a["n"] += b["n"]
            a["epe_sum"] += b["epe_sum"]
            a["sq_sum"] += b["sq_sum"]
            a["ev"].extend(b["ev"])

    def result(self) -> dict:
        n = self.n
        out = {"aae_deg": self.aae_sum / n if n else None,
               "epe_px": self.epe_sum / n if n else None, "pixels": n}
        for k in CLASSES:
            c = self.cls[k]
            m = c["n"]
            ev = np.concatenate(c["ev"]) if m else None
            out[k] = {"v_rms": float(np.sqrt(c["sq_sum"] / m)) if m else None,
                      "v_p95": float(np.percentile(ev, 95)) if m else None,
                      "epe_px": c["epe_sum"] / m if m else None,
                      "pixels": m}
        return out


def _scene_dir(cache: Path, size, frames, supersample) -> str:
    """The cache's scene sub-directory, as ``ridgeflow obstacle-bench`` names it."""
    if tuple(size) == (320, 240) and frames is None and supersample is None:
        return "scenes"
    return f"scenes-{size[0]}x{size[1]}-{frames}-{supersample}"


def scene_errors(job) -> tuple:
    """One scene (a process-pool job): render it if the cache lacks it, run every
    configuration, and return ``(family, name, {config: (ErrorPool, fields, valid
    interior pixels, interior pixels)})``."""
    from ridgeflow.sim.obstacle_bench import ensure_scene
    fam, seed, configs, model, cache, size, frames, supersample = job
    half = max(c.frames_needed for c in configs) // 2
    name = scene_name(fam, seed)
    sp = draw_scene(fam, seed, width=size[0], height=size[1], frames=frames,
                    supersample=supersample)
    scene = ensure_scene(Path(cache) / _scene_dir(cache, size, frames, supersample) / name, sp)
    paths = list_frames(scene)
    images = [load_grey(p) for p in paths]
    exact = [read_flo(scene / "flow" / (p.stem + ".flo")) for p in paths]
    labels: dict[int, np.ndarray] = {}
    out = {}
    for cfg in configs:
        pool, nfields, valid_px, interior_px = ErrorPool(), 0, 0, 0
        for centre, st in FlowModel(cfg, model).run(images):
            if not half <= centre < len(images) - half:
                continue
            if centre not in labels:
                labels[centre] = scene_labels(sp, centre)
            pool.add(field_errors(st.flow_px, exact[centre], st.valid, labels[centre]))
            inner = interior_mask(st.valid.shape, BORDER)
            nfields += 1
            valid_px += int(np.count_nonzero(st.valid & inner))
            interior_px += int(np.count_nonzero(inner))
        out[cfg.name] = (pool, nfields, valid_px, interior_px)
    return fam, name, out


def flow_benchmark(seed_set="tuning", families=None, configs=None, model="fixed",
                   cache=None, seeds=None, jobs=None, quiet=False,
                   size=(320, 240), frames=None, supersample=None) -> dict:
    """Run the benchmark (see the module docstring); returns the JSON object."""
    from ridgeflow.sim.obstacle_bench import check_seed_set
    families = check_seed_set(seed_set, families)
    if model not in MODELS:
        raise InputError(f"unknown model {model!r} (known: {', '.join(MODELS)})")
    names = list(dict.fromkeys(configs or DEFAULT_CONFIGS))
    cfgs = [resolve_config(n) for n in names]
    if frames is not None and frames < 1:
        raise InputError("--frames must be at least 1")
    n_frames = frames if frames is not None else min(FAMILIES[f].frames for f in families)
    short = [c.name for c in cfgs if c.frames_needed > n_frames]
    if short:
        raise InputError(f"configuration {short[0]!r} needs {resolve_config(short[0]).frames_needed} "
                         f"frames per flow field, the scenes have {n_frames}")
    if jobs is None:
        jobs = os.cpu_count() or 1
    if jobs < 1:
        raise InputError(f"--jobs must be at least 1, not {jobs}")
    chosen = tuple(seeds) if seeds else None
    if cache is None:
        from ridgeflow.sim.harness.cache_dir import cache_dir
        cache = cache_dir("obstacle-bench")
    work = [(f, s, cfgs, model, str(cache), tuple(size), frames, supersample)
            for f in families for s in family_seeds(seed_set, f)
            if chosen is None or s in chosen]
    if not work:
        raise InputError(f"no scene of the {seed_set} set matches the seeds and families given")
    t0 = time.perf_counter()
    per_scene = {}
    bar = tqdm(total=len(work), desc="flow-bench", unit="scene", file=sys.stderr,
               disable=quiet, leave=False)
    try:
        if jobs == 1:
            for job in work:
                fam, name, res = scene_errors(job)
                per_scene[name] = (fam, res)
                bar.update()
        else:
            with ProcessPoolExecutor(max_workers=min(jobs, len(work))) as ex:
                for fam, name, res in ex.map(scene_errors, work):
                    per_scene[name] = (fam, res)
                    bar.update()
    finally:
        bar.close()
    n = max(c.frames_needed for c in cfgs)
    result = {"seed_set": seed_set, "model": model, "size": list(size),
              "centres": [n // 2, n_frames - 1 - n // 2],
              "seeds": {f: [s for g, s, *_ in work if g == f] for f in families},
              "families": families, "border": BORDER, "configs": {}}
    for cfg in cfgs:
        overall = ErrorPool()
        fams = {f: ErrorPool() for f in families}
        nfields = valid_px = interior_px = 0
        for fam, res in per_scene.values():
            pool, n, v, i = res[cfg.name]
            overall.merge(pool)
            fams[fam].merge(pool)
            nfields, valid_px, interior_px = nfields + n, valid_px + v, interior_px + i
        result["configs"][cfg.name] = {
            "frames_needed": cfg.frames_needed,
            "fields": nfields,
            "density": valid_px / interior_px if interior_px else None,
            "memory_port": memory_port_bytes(cfg),
            "overall": overall.result(),
            "per_family": {f: p.result() for f, p in fams.items()},
        }
    result["wall_seconds"] = round(time.perf_counter() - t0, 1)
    return result
