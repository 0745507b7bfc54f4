"""The ridge estimator and the flow solution (steps 5 and 6 of algorithm 2).

Least squares solves ``[t1 t4; t4 t2] (u, v) = -(t5, t6)``.  Where the tensor
is ill-conditioned (``det = t1*t2 - t4^2 < det_threshold`` in real units), a
ridge term ``k`` is added to both diagonal entries, with Wei's bit-level form

    k = RSS(thetaN) / k_divisor,  RSS(u, v) = t3 + 2 t5 u + 2 t6 v
                                            + t1 u^2 + 2 t4 u v + t2 v^2,

where thetaN is the raw flow of the pixel directly above (``neighbour_preset``
on row 0): the row feedback loop.  Then, with ``a1 = t1 + k``, ``a2 = t2 + k``
and ``det = a1*a2 - t4^2``::

    u = (t6*t4 - t5*a2) / det,  v = (t5*t4 - t6*a1) / det,

clamped to ``[flow_min, flow_max]``; a pixel whose u or v the clamp
limited is flagged ``clamped`` (the range guard).  Where ``det <= 0`` (flat
texture, a zero determinant without ridge) the data say nothing: the pixel keeps the
raw flow of the pixel above (full precision; (0, 0) on row 0, so a flat frame
gives zero flow) with valid = 0.  Measured on Yosemite (paper): 6.36 deg against 6.56
deg with flow (0, 0) there.

Integer contract (:func:`ridge_flow_fixed`), all on the 16-bit tensor T
(real = T / 2^tf, tf = tensor_frac_bits):

- gate: ``T1*T2 - T4^2 < det_threshold * 2^(2 tf)`` (exact compare).
- thetaN: ``(Un, Vn) = (U, V) >> (flow_frac_bits - fn)`` of the row above
  (floor; fn = neighbour_frac_bits), ``preset << fn`` on row 0.
- ``RSS = T3*2^(2fn) + 2^(fn+1) (T5 Un + T6 Vn) + T1 Un^2 + 2 T4 Un Vn + T2 Vn^2``
  (real RSS = RSS / 2^(tf + 2 fn)).
- ``K = min((max(RSS, 0) * mul) >> shift, k_max)`` with ``(mul, shift) =
  cfg.k_scale``, a 7-bit constant multiply (paper: 73 / 2^19, i.e. RSS/7182.0
  against the exact RSS/7168, 0.2 % less k).  K is in tensor units (2^-tf).
- ``A1 = T1 + K``, ``A2 = T2 + K``, ``D = A1*A2 - T4^2``,
  ``Nu = T6*T4 - T5*A2``, ``Nv = T5*T4 - T6*A1`` (exact; real ratios equal
  the integer ratios).
- division (:func:`divide_clamp`): ``q = min(floor(|N| * 2^(F+1) / D), 2^Q - 1)``
  (Q = ``quotient_bits``, what a restoring divider of Q stages produces),
  ``r = (q + 1) >> 1`` (round half up of the magnitude), then the sign, and
  the clamp to ``[flow_min, flow_max] * 2^F``.  F = flow_frac_bits.
- ``D <= 0``: ``(U, V)`` = the raw flow above ((0, 0) on row 0), valid = 0.
- clamped (:func:`clamp_hit`): ``D > 0`` and, for U or V, the rounded
  magnitude ``r`` exceeds the clamp's bound (``flow_max * 2^F`` for ``N >=
  0``, ``-flow_min * 2^F`` for ``N < 0``), i.e. the division's result was
  limited.  A saturated quotient (``q = 2^Q - 1``) is always limited, since
  ``2^Q - 1 > 2 * max(-flow_min, flow_max) * 2^F``; a result exactly at the
  bound is not clamped.  0 where ``D <= 0`` (the pixel divides nothing, even
  when the raw flow it takes from above was clamped).
- confidence (:func:`confidence_code`): a 4-bit code of the smallest
  eigenvalue of the matrix the division inverts, ``lambda_min ~ D / (A1 +
  A2)``, on a log2 scale without a divider: ``bitlen(D) - bitlen(A1 + A2) +
  CONFIDENCE_OFFSET`` (``bitlen`` the position of the leading one plus one,
  a priority encoder), saturated to [1, 15] where ``D > 0``; 0 where ``D <=
  0``.  One step is a factor of two of ``lambda_min`` (the code is exact to
  within one step: each ``bitlen`` floors its own log2).
"""

from __future__ import annotations

import numpy as np

__all__ = ["divide_clamp", "clamp_hit", "confidence_code", "bit_length",
           "CONFIDENCE_BITS", "CONFIDENCE_OFFSET", "ridge_flow_fixed", "ridge_flow_float", "RidgeResult"]


#: Width of the per-pixel confidence code.
CONFIDENCE_BITS = 4
#: Added to ``bitlen(D) - bitlen(A1 + A2)``: the code of a pixel whose
#: ``lambda_min`` is about 2^(c - 2 - tensor_frac_bits) in real units is ``c``.
CONFIDENCE_OFFSET = 2


class RidgeResult(dict):
    """Per-pixel results: ``det_tensor``, ``gate``, ``rss``, ``k``, ``det``,
    ``raw`` (H, W, 2), ``valid`` (H, W) bool, ``clamped`` (H, W) bool (the clamp
    limited u or v), ``confidence`` (H, W) int (:func:`confidence_code`)."""

    __getattr__ = dict.__getitem__


def _divide(n: np.ndarray, d: np.ndarray, cfg):
    """(rounded and clamped result, whether the clamp limited it), both 0 where d <= 0."""
    f = cfg.flow_frac_bits
    ok = d > 0
    dd = np.where(ok, d, 1)
    q = np.minimum((np.abs(n) << (f + 1)) // dd, (1 << cfg.quotient_bits) - 1)
    r = (q + 1) >> 1
    bound = np.where(n < 0, (-cfg.flow_min) << f, cfg.flow_max << f)
    out = np.where(n < 0, -np.minimum(r, bound), np.minimum(r, bound))
    return np.where(ok, out, 0), ok & (r > bound)


def divide_clamp(n: np.ndarray, d: np.ndarray, cfg) -> np.ndarray:
    """The divider's contract: round(n / d) in 2^-F units, clamped; 0 where d <= 0."""
    return _divide(n, d, cfg)[0]


def clamp_hit(n: np.ndarray, d: np.ndarray, cfg) -> np.ndarray:
    """Where :func:`divide_clamp` limits its result: ``d > 0`` and the rounded
    magnitude exceeds the clamp's bound of the result's sign (bool)."""
    return _divide(n, d, cfg)[1]


def bit_length(x: np.ndarray) -> np.ndarray:
    """``floor(log2(x)) + 1`` for ``x >= 1`` (the position of the leading one plus
    one, for integers), 0 for ``x < 1``; int64.  Exact (the binary exponent of
    ``frexp``) for integers below 2^53."""
    x = np.asarray(x, np.float64)
    return np.where(x >= 1, np.frexp(x)[1], 0).astype(np.int64)


def confidence_code(det: np.ndarray, trace: np.ndarray) -> np.ndarray:
    """The confidence code of the ridge contract: ``clip(bit_length(det) -
    bit_length(trace) + CONFIDENCE_OFFSET, 1, 2^CONFIDENCE_BITS - 1)`` where
    ``det > 0``, 0 elsewhere.  ``det`` and ``trace`` in the tensor's integer
    units (``D`` and ``A1 + A2``; the float model passes its own scaled to
    them)."""
    c = bit_length(det) - bit_length(trace) + CONFIDENCE_OFFSET
    c = np.clip(c, 1, (1 << CONFIDENCE_BITS) - 1)
    return np.where(np.asarray(det) > 0, c, 0).astype(np.int64)


def ridge_flow_fixed(T: np.ndarray, cfg) -> RidgeResult:
    """Integer ridge estimator and flow, row by row (the feedback is causal)."""
    T = T.astype(np.int64)
    H, W, _ = T.shape
    T1, T2, T3, T4, T5, T6 = (T[..., i] for i in range(6))
    det_t = T1 * T2 - T4 * T4
    gate = det_t < cfg.det_threshold_int if cfg.ridge else np.zeros((H, W), bool)
    fn, f = cfg.neighbour_frac_bits, cfg.flow_frac_bits
    mul, shift = cfg.k_scale
    raw = np.zeros((H, W, 2), np.int64)
    rss = np.zeros((H, W), np.int64)
    k = np.zeros((H, W), np.int64)
    det = np.zeros((H, W), np.int64)
    clamped = np.zeros((H, W), bool)
    confidence = np.zeros((H, W), np.int64)
    t3s = T3 << (2 * fn)
    for y in range(H):
        if y == 0:
            above_u = above_v = np.zeros(W, np.int64)
            un = np.full(W, cfg.neighbour_preset[0] << fn, np.int64)
            vn = np.full(W, cfg.neighbour_preset[1] << fn, np.int64)
        else:
            above_u, above_v = raw[y - 1, :, 0], raw[y - 1, :, 1]
            un, vn = above_u >> (f - fn), above_v >> (f - fn)
        if cfg.ridge:
            r = (t3s[y] + ((T5[y] * un + T6[y] * vn) << (fn + 1))
                 + T1[y] * un * un + 2 * T4[y] * un * vn + T2[y] * vn * vn)
            rss[y] = r
            k[y] = np.where(gate[y], np.minimum((np.maximum(r, 0) * mul) >> shift,
                                                cfg.k_max), 0)
        a1 = T1[y] + k[y]
        a2 = T2[y] + k[y]
        det[y] = a1 * a2 - T4[y] * T4[y]
        nu = T6[y] * T4[y] - T5[y] * a2
        nv = T5[y] * T4[y] - T6[y] * a1
        ok = det[y] > 0
        qu, hit_u = _divide(nu, det[y], cfg)
        qv, hit_v = _divide(nv, det[y], cfg)
        raw[y, :, 0] = np.where(ok, qu, above_u)
        raw[y, :, 1] = np.where(ok, qv, above_v)
        clamped[y] = hit_u | hit_v
        confidence[y] = confidence_code(det[y], a1 + a2)
    return RidgeResult(det_tensor=det_t, gate=gate, rss=rss, k=k, det=det,
                       raw=raw, valid=det > 0, clamped=clamped, confidence=confidence)


def ridge_flow_float(t: np.ndarray, cfg, saturate: bool = True) -> RidgeResult:
    """Float reference: real units, exact division, thetaN unquantised."""
    t = t.astype(np.float64) / float(1 << cfg.tensor_frac_bits)
    H, W, _ = t.shape
    t1, t2, t3, t4, t5, t6 = (t[..., i] for i in range(6))
    det_t = t1 * t2 - t4 * t4
    gate = det_t < cfg.det_threshold if cfg.ridge else np.zeros((H, W), bool)
    kmax = cfg.k_max / float(1 << cfg.tensor_frac_bits)
    raw = np.zeros((H, W, 2))
    rss = np.zeros((H, W))
    k = np.zeros((H, W))
    det = np.zeros((H, W))
    clamped = np.zeros((H, W), bool)
    confidence = np.zeros((H, W), np.int64)
    tf = cfg.tensor_frac_bits
    for y in range(H):
        if y == 0:
            above_u = above_v = np.zeros(W)
            un = np.full(W, float(cfg.neighbour_preset[0]))
            vn = np.full(W, float(cfg.neighbour_preset[1]))
        else:
            above_u, above_v = raw[y - 1, :, 0], raw[y - 1, :, 1]
            un, vn = above_u, above_v
        if cfg.ridge:
            r = (t3[y] + 2 * t5[y] * un + 2 * t6[y] * vn
                 + t1[y] * un * un + 2 * t4[y] * un * vn + t2[y] * vn * vn)
            rss[y] = r
            kk = np.maximum(r, 0) / cfg.k_divisor
            if saturate:
                kk = np.minimum(kk, kmax)
            k[y] = np.where(gate[y], kk, 0.0)
        a1 = t1[y] + k[y]
        a2 = t2[y] + k[y]
        det[y] = a1 * a2 - t4[y] * t4[y]
        ok = det[y] > 0
        dd = np.where(ok, det[y], 1.0)
        u = (t6[y] * t4[y] - t5[y] * a2) / dd
        v = (t5[y] * t4[y] - t6[y] * a1) / dd
        raw[y, :, 0] = np.where(ok, np.clip(u, cfg.flow_min, cfg.flow_max), above_u)
        raw[y, :, 1] = np.where(ok, np.clip(v, cfg.flow_min, cfg.flow_max), above_v)
        clamped[y] = ok & ((u < cfg.flow_min) | (u > cfg.flow_max)
                           | (v < cfg.flow_min) | (v > cfg.flow_max))
        confidence[y] = confidence_code(det[y] * float(1 << (2 * tf)),
                                        (a1 + a2) * float(1 << tf))
    return RidgeResult(det_tensor=det_t, gate=gate, rss=rss, k=k, det=det,
                       raw=raw, valid=det > 0, clamped=clamped, confidence=confidence)
