"""What a simulated design must output, as the words on its streams, and the comparison.

The golden models (:mod:`ridgeflow.golden`) give arrays; the hardware gives stream
words.  This module is the one place that turns the former into the latter (with the
hardware's own payload layouts, :mod:`ridgeflow.sim.payload_codec`) and compares
them, for every harness: the stage runs (:mod:`ridgeflow.sim.harness.stage_run`), the
whole sensor in Verilator (:mod:`ridgeflow.sim.harness.sensor_run`), the sensor in
Amaranth's simulator (``tests/hdl/sensor``) and in cocotb (``tests/sim/cocotb``).

Stage words (``ridgeflow sim --stage der|ofc|flow``): a derivative set is
``{gx, gy, gt}`` of :func:`ridgeflow.hdl.flow.derivatives.derivative_layout`, a flow
word ``{u, v, valid, clamped, confidence}`` of :func:`ridgeflow.hdl.flow.pipeline.flow_layout`.  The
sensor's ``m_axis_flow_tdata`` carries the same flow word (``valid`` at bit
:data:`FLOW_VALID_BIT`, ``clamped`` at bit :data:`FLOW_CLAMPED_BIT`, ``confidence``
in bits :data:`FLOW_CONFIDENCE_BITS`), its
``m_axis_mask_tdata`` bit 0 obstacle, bit 1 valid.
"""

from __future__ import annotations

import numpy as np

from ridgeflow.golden.flow.frame_store import lockstep_words
from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.golden.sensor.frame_guard import guard_frames
from ridgeflow.golden.sensor.reference import expected_sensor_outputs
from ridgeflow.hdl.flow.derivatives import derivative_bits, derivative_layout
from ridgeflow.hdl.flow.pipeline import flow_layout
from ridgeflow.hdl.flow.stage_tops import output_centre_offset, startup_frames
from ridgeflow.sim.payload_codec import pack, unpack

__all__ = ["FLOW_VALID_BIT", "FLOW_CLAMPED_BIT", "FLOW_CONFIDENCE_BITS", "derivative_words",
           "flow_words", "decode_flow", "decode_clamped", "decode_confidence",
           "stage_input_frames", "expected_frames", "compare_frames",
           "sensor_expected_words", "sensor_expected_words_of_stream",
           "compare_sensor_frames", "compare_sensor_masks", "mask_words"]

#: Bit of ``valid`` in a flow word (``m_axis_flow_tdata``).
FLOW_VALID_BIT = 32
#: Bit of ``clamped`` in a flow word: the pixel's raw flow was limited to the clamp range.
FLOW_CLAMPED_BIT = 33
#: (lowest bit, width) of ``confidence`` in a flow word: bits 37:34.
FLOW_CONFIDENCE_BITS = (34, 4)


def derivative_words(d, cfg=None) -> np.ndarray:
    """Words of derivative sets ``d`` (..., 3) as pipeline 1 of ``cfg`` emits them
    (:func:`~ridgeflow.hdl.flow.derivatives.derivative_layout`; without ``cfg``
    signed bytes)."""
    return pack({"gx": d[..., 0], "gy": d[..., 1], "gt": d[..., 2]}, derivative_layout(cfg))


def flow_words(stages, cfg) -> np.ndarray:
    """Words of a flow field (:class:`~ridgeflow.golden.flow.model.FlowStages`: its
    integer ``flow``, ``valid``, ``clamped`` and ``confidence``) as the flow core emits
    them (uint64)."""
    return np.asarray(pack({"u": stages.flow[..., 0], "v": stages.flow[..., 1],
                            "valid": stages.valid.astype(np.int64),
                            "clamped": stages.clamped.astype(np.int64),
                            "confidence": stages.confidence.astype(np.int64)},
                           flow_layout(cfg)),
                      np.uint64)


def decode_flow(words, cfg):
    """(flow px (H, W, 2) float32, valid (H, W) bool) from flow words."""
    f = unpack(words, flow_layout(cfg))
    scale = float(1 << cfg.output_frac_bits)
    flow = np.stack([f["u"], f["v"]], -1).astype(np.float32) / scale
    return flow, f["valid"].astype(bool)


def decode_clamped(words, cfg) -> np.ndarray:
    """(H, W) bool from flow words: the pixels whose raw flow the flow core clamped."""
    return unpack(words, flow_layout(cfg))["clamped"].astype(bool)


def decode_confidence(words, cfg) -> np.ndarray:
    """(H, W) int64 from flow words: the flow core's confidence code (0 where not valid)."""
    return unpack(words, flow_layout(cfg))["confidence"].astype(np.int64)


def stage_input_frames(stage, frames, cfg, store="onchip"):
    """(input word frames, index of the camera frame each belongs to) of a stage top.

    ``der`` and ``flow`` take camera pixels; ``ofc`` takes derivative sets (of the
    frames with a whole derivative window).  ``store="external"``: the stage has no
    frame store of its own and takes the store's lockstep words
    (:func:`ridgeflow.golden.flow.frame_store.lockstep_words`).
    """
    if stage in ("der", "flow"):
        words = [np.asarray(f, np.uint64) for f in frames]
        if store == "external":
            words = lockstep_words(words, cfg.derivative_window - 1, 8)
        return words, list(range(len(frames)))
    ds = FlowModel(cfg).derivative_sets(frames)
    idx = sorted(ds)
    words = [derivative_words(ds[j], cfg) for j in idx]
    if store == "external" and cfg.derivative_sets > 1:
        words = lockstep_words(words, cfg.derivative_sets - 1, 3 * derivative_bits(cfg))
    return words, idx


def expected_frames(stage, frames, cfg) -> dict:
    """{output frame index: expected word frame} for the outputs of a stage top whose
    window is whole (the start-up outputs are not compared)."""
    inputs, belongs = stage_input_frames(stage, frames, cfg)
    n_out = len(inputs)
    skip = startup_frames(stage, cfg)
    off = output_centre_offset(stage, cfg)
    model = FlowModel(cfg)
    out = {}
    if stage == "der":
        ds = model.derivative_sets(frames)
        for n in range(skip, n_out):
            out[n] = derivative_words(ds[belongs[n] - off], cfg)
    elif stage == "ofc":
        ds = model.derivative_sets(frames)
        k = cfg.derivative_sets
        for n in range(skip, n_out):
            sets = [ds[belongs[n] - k + 1 + q] for q in range(k)]
            out[n] = flow_words(model.flow_from_derivatives(sets), cfg)
    else:
        for centre, st in model.run(frames):
            out[centre + off] = flow_words(st, cfg)
    return out


def compare_frames(got: dict, expected: dict, limit=10):
    """Mismatch count and the first few mismatches, by frame, row and column.

    A missing frame, or one of the wrong size, counts every pixel of it."""
    total, first = 0, []
    for n, exp in sorted(expected.items()):
        g = got.get(n)
        if g is None or g.shape != exp.shape:
            total += exp.size
            first.append({"frame": n, "error": "missing or wrong size",
                          "shape": None if g is None else list(g.shape)})
            continue
        bad = np.argwhere(g != exp)
        total += len(bad)
        for y, x in bad[:max(0, limit - len(first))]:
            first.append({"frame": n, "row": int(y), "col": int(x),
                          "got": int(g[y, x]), "expected": int(exp[y, x])})
    return total, first[:limit]


# -- the whole sensor ------------------------------------------------------------------

def mask_words(obstacle, valid) -> np.ndarray:
    """``m_axis_mask_tdata`` words: bit 0 obstacle, bit 1 valid."""
    return np.asarray(obstacle, np.uint64) | np.asarray(valid, np.uint64) << np.uint64(1)


def sensor_expected_words(frames, bad, cfg, camera=None, params=None) -> list[dict]:
    """What the sensor must output for input frames ``frames`` (as the input guard
    completes them) and their ``bad`` flags, per frame:

    ``{"flow": words or None, "mask": (H, W) bool or None, "mask_pixel_valid",
    "mask_valid", "rho", "speed_k"}``.  ``flow`` is None for the start-up frames,
    which must come out with ``valid`` = 0 at every pixel whatever their ``u``, ``v``;
    the mask entries need a ``camera`` (the sensor has the obstacle pipeline).
    From :func:`ridgeflow.golden.sensor.reference.expected_sensor_outputs`.
    """
    items = expected_sensor_outputs(frames, bad, cfg, camera, params)
    for it in items:
        if it["flow"] is not None:
            it["flow"] = flow_words(it["flow"], cfg)
    return items


def sensor_expected_words_of_stream(pixels, width, height, cfg, camera=None, params=None):
    """``(sensor_expected_words(...), bad flags)`` for a raw pixel stream
    ``[(data, sof, eol), ...]`` that may be malformed: the frames are what the input
    guard makes of it (:func:`ridgeflow.golden.sensor.frame_guard.guard_frames`)."""
    frames, bad = guard_frames(pixels, width, height)
    frames = [np.array(f, np.uint8) for f in frames]
    return sensor_expected_words(frames, bad, cfg, camera, params), bad


def compare_sensor_frames(got, expected, limit=10):
    """``(mismatches, first few)`` of flow frames ``got`` ({frame: words}) against
    ``expected`` ({frame: words or None}): words that differ from the golden frames,
    plus the start-up frames' pixels with ``valid`` = 1, plus one per missing or extra
    frame."""
    full = {k: e for k, e in expected.items() if e is not None}
    total, first = compare_frames(got, full, limit)
    for k, e in sorted(expected.items()):
        if e is not None:
            continue
        g = got.get(k)
        if g is None:
            total += 1
            first.append({"frame": k, "error": "missing start-up frame"})
            continue
        v = np.argwhere((np.asarray(g, np.uint64) >> np.uint64(FLOW_VALID_BIT)) & np.uint64(1))
        total += len(v)
        for y, x in v[:max(0, limit - len(first))]:
            first.append({"frame": k, "row": int(y), "col": int(x), "got": int(g[y, x]),
                          "error": "valid = 1 in a start-up frame"})
    if len(got) != len(expected):
        total += 1
        first.insert(0, {"error": f"{len(got)} output frames for {len(expected)} input "
                                  f"frames"})
    return int(total), first[:limit]


def compare_sensor_masks(got, expected, limit=10):
    """``(mismatches, first few)`` of mask frames ``got`` (list of (H, W) words: bit 0
    obstacle, bit 1 valid) against ``expected`` ({frame: (obstacle, valid)} boolean
    arrays): pixels whose word differs (any bit), plus one per missing or extra frame."""
    total, first = 0, []
    for k, (obstacle, valid) in sorted(expected.items()):
        exp = mask_words(obstacle, valid)
        g = got[k] if k < len(got) else None
        if g is None or g.shape != exp.shape:
            total += exp.size
            first.append({"mask_frame": k, "error": "missing or wrong size",
                          "shape": None if g is None else list(g.shape)})
            continue
        bad = np.argwhere(np.asarray(g, np.uint64) != exp)
        total += len(bad)
        for y, x in bad[:max(0, limit - len(first))]:
            first.append({"mask_frame": k, "row": int(y), "col": int(x),
                          "got": int(g[y, x]), "expected": int(exp[y, x])})
    if len(got) != len(expected):
        total += 1
        first.insert(0, {"error": f"{len(got)} mask frames for {len(expected)} input frames"})
    return int(total), first[:limit]
