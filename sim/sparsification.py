"""Sparsification of the flow core's per-pixel confidence (``ridgeflow sparsification``).

The flow core gives every output pixel a 4-bit confidence
(:attr:`ridgeflow.golden.flow.model.FlowStages.confidence`, bits 37:34 of the
flow word).  A confidence means something when the pixels it ranks first
have the smallest errors: this scores the most confident :data:`FRACTIONS`
(10 %, 25 %, 50 %, 100 %) of the scored pixels against ground truth.

Sequences: the bundled ``yosemite`` (one field at yos9, sky and an 8-pixel
border excluded, as ``ridgeflow eval``); a frame directory with ``--gt
FILE.flo --at FRAME`` (one field); or a scene written by ``ridgeflow scene``
(a directory with ``flow/frameNNNN.flo``): every frame with a whole window
and an exact flow file, pooled.

Scored pixels: valid (the core's flag), ``--border`` pixels (default 8) from
every edge, known ground truth, and not Yosemite's sky.  Ranking: by
confidence, most confident first; the code has 15 levels, so a fraction
usually ends inside one level, and that level's pixels count with their mean
error (the expected error of any choice among equally confident pixels: the
figures depend on no tie order).  ``oracle`` ranks by the pixel's own
end-point error instead: the best any confidence could do.

Keys: ``fractions`` (per fraction: ``fraction``, ``pixels``, ``aae_deg``,
``epe_px``, ``min_confidence``: the lowest code among them, ``oracle_epe_px``),
``histogram`` (scored pixels per code 0..15), ``pixels``, ``fields``,
``half_epe_ratio`` and ``half_aae_ratio`` (the most confident half's mean error over
all pixels' mean error; at most 0.5 is the target).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ridgeflow.golden.flow.metrics import angular_error_deg, endpoint_error, yosemite_mask
from ridgeflow.golden.flow.model import MODELS, FlowModel, interior_mask
from ridgeflow.golden.flow.ridge import CONFIDENCE_BITS
from ridgeflow.golden.io.flo import read_flo, unknown_mask
from ridgeflow.golden.io.images import list_frames

from ridgeflow.sim.errors import InputError, read_error
from ridgeflow.sim.flow_source import config_or_error
from ridgeflow.sim.sequences import BUNDLED, load_frames, resolve_sequence

__all__ = ["FRACTIONS", "sparsification", "sparsification_curve"]

#: The most confident shares of the scored pixels that are scored.
FRACTIONS = (0.10, 0.25, 0.50, 1.00)


def _ranked_mean(conf, err, n):
    """Mean of ``err`` over the ``n`` most confident pixels, the boundary level's
    pixels counting with its mean error; and that level."""
    levels = np.arange((1 << CONFIDENCE_BITS) - 1, -1, -1)
    total, taken = 0.0, 0
    for c in levels:
        sel = conf == c
        k = int(np.count_nonzero(sel))
        if not k:
            continue
        s = float(np.sum(err[sel]))
        if taken + k >= n:
            total += s * (n - taken) / k
            return total / n, int(c)
        total += s
        taken += k
    return (total / taken if taken else None), 0


def sparsification_curve(conf, aae, epe, fractions=FRACTIONS) -> dict:
    """The curve of 1-D arrays over the scored pixels (module doc's keys, without
    ``fields``)."""
    conf = np.asarray(conf, np.int64)
    n_all = int(conf.size)
    if n_all == 0:
        raise InputError("no pixel to score (no valid pixel with ground truth inside the "
                         "border)")
    order = np.sort(np.asarray(epe, np.float64))
    rows = []
    for f in fractions:
        n = max(1, int(round(f * n_all)))
        a, c = _ranked_mean(conf, aae, n)
        e, _ = _ranked_mean(conf, epe, n)
        rows.append({"fraction": f, "pixels": n, "aae_deg": a, "epe_px": e,
                     "min_confidence": c, "oracle_epe_px": float(order[:n].mean())})
    full = rows[-1] if fractions[-1] == 1.0 else None
    half = next((r for r in rows if r["fraction"] == 0.5), None)
    out = {"fractions": rows, "pixels": n_all,
           "histogram": np.bincount(conf, minlength=1 << CONFIDENCE_BITS).tolist()}
    if full and half:
        out["half_epe_ratio"] = half["epe_px"] / full["epe_px"] if full["epe_px"] else None
        out["half_aae_ratio"] = half["aae_deg"] / full["aae_deg"] if full["aae_deg"] else None
    return out


def _fields(sequence, gt_path, at, cfg, model):
    """[(flow stages, ground truth, frame name)] of the fields to score."""
    bundled = BUNDLED.get(sequence, {})
    gt_path = gt_path or bundled.get("gt")
    at = at or bundled.get("at")
    directory = resolve_sequence(sequence)
    if not directory.is_dir():
        raise InputError(f"no such frame directory: {directory}")
    names = [p.name for p in list_frames(directory)]
    half = cfg.frames_needed // 2
    fm = FlowModel(cfg, model)
    if gt_path is None and at is None and (directory / "flow").is_dir():
        frames, _ = load_frames(str(directory))
        out = []
        for centre, st in fm.run(frames):
            flo = directory / "flow" / (Path(names[centre]).stem + ".flo")
            if flo.is_file():
                out.append((st, _read_gt(flo), names[centre]))
        if not out:
            raise InputError(f"{directory} has no exact flow file for any of its frames "
                             f"with a whole window ({cfg.frames_needed} frames)")
        return out
    if gt_path is None or at is None:
        raise InputError(f"--gt FILE.flo and --at FRAME are required for {sequence} (or a "
                         f"scene directory of ridgeflow scene, with its flow/ files)")
    if at not in names:
        raise InputError(f"frame {at!r} is not among the {len(names)} frames of {directory}")
    i = names.index(at)
    if i - half < 0 or i + half >= len(names):
        raise InputError(f"configuration {cfg.name!r} needs {half} frames on each side of "
                         f"{at}; {directory} has {i} before and {len(names) - 1 - i} after")
    frames, _ = load_frames(str(directory), i - half, i + half + 1)
    return [(fm.flow(frames), _read_gt(gt_path), at)]


def _read_gt(path):
    try:
        return read_flo(path)
    except (ValueError, OSError) as exc:
        raise read_error(path, exc, "ground truth") from None


def sparsification(sequence, gt_path=None, at=None, border=None, sky=False,
                   model="fixed", config="paper") -> dict:
    """The sparsification of one sequence's flow fields; the JSON result as a dict."""
    if model not in MODELS:
        raise InputError(f"--model must be one of {', '.join(MODELS)} (the golden models "
                         f"give the confidence), not {model!r}")
    cfg = config_or_error(config)
    bundled = BUNDLED.get(sequence, {})
    if border is None:
        border = bundled.get("border", 8)
    if border < 0:
        raise InputError(f"--border must be >= 0, not {border}")
    sky = sky or bundled.get("sky", False)
    confs, aaes, epes, frames = [], [], [], []
    for st, gt, name in _fields(sequence, gt_path, at, cfg, model):
        h, w = st.valid.shape
        if gt.shape[:2] != (h, w):
            raise InputError(f"ground truth of {name} is {gt.shape[1]}x{gt.shape[0]} but "
                             f"the frames are {w}x{h}")
        known = ~unknown_mask(gt)
        gt0 = np.where(known[..., None], gt, 0.0).astype(np.float64)
        scored = st.valid & interior_mask((h, w), border) & known
        if sky:
            scored &= yosemite_mask(gt)
        est = st.flow_px.astype(np.float64)
        confs.append(st.confidence[scored])
        aaes.append(angular_error_deg(est, gt0)[scored])
        epes.append(endpoint_error(est, gt0)[scored])
        frames.append(name)
    r = sparsification_curve(np.concatenate(confs), np.concatenate(aaes),
                             np.concatenate(epes))
    r.update({"sequence": sequence, "config": cfg.name, "model": model, "border": border,
              "sky_excluded": sky, "fields": len(frames), "frames": frames})
    return r
