"""The obstacle detector's decision with the ground model taken from the ground truth.

A diagnostic, not a detector: :class:`OracleGroundDetector` is told which
pixels are obstacle, and fits the floor to the others.  It answers one
question about the design: how much of the recall that the flow core's ``v``
could give is lost in the detector's own ground model (its de-rotation,
de-translation and noise estimate, steps 1-5 and 7 of
:mod:`ridgeflow.golden.obstacle.model`), and how much in the flow itself.

Per frame, from the *reference pixels* (valid and not obstacle in the ground
truth), in px/frame floats:

1. one rotation parameter ``rho`` for the whole frame (the ground-plane model
   ``beta_j = rho s_j``), by least squares over every row with each row's own
   offset (the pooled within-row fit: ``rho = sum_j s_j Sxv'_j / sum_j s_j^2
   Sxx'_j`` with ``Sxv'_j``, ``Sxx'_j`` the row's centred sums);
2. each row's offset ``a_j = mean(v) - rho s_j mean(x)`` over its reference
   pixels, in rows without floor as well (a textured background at a finite
   distance has a translational flow; the detector assumes 0 there);
3. each row's noise ``N_j = 2 mean(max(-e', 0))`` over its reference pixels,
   ``e' = sg (v - a_j - rho s_j x)`` (``sg = +1`` on floor rows, ``-1``
   without floor: the design's estimator, step 3, on the true floor of the
   row alone instead of a running average over gated inliers).

Then the design's decision with the same :class:`ObstacleParams`: floor rows
``D_j = parallax_scale max(a_j, 0) + sigma + noise_scale N_j``, rows without
floor ``D_j = sigma + sky_noise_scale N_j``, candidate ``e' > threshold D_j``;
the parallax rule (a floor row has candidates only when ``a_j >
parallax_min N_j``; ``parallax_min = 0`` turns it off) and ``no_floor_rows``
as in the design; no consistency rule (it guards against a wrong ground
model, which this one is not); a row with fewer than two reference pixels
has no candidates.  The spatial majority and the temporal vote are the
design's (:func:`ridgeflow.golden.obstacle.model.majority`,
:func:`ridgeflow.golden.obstacle.model.temporal_vote`).

Not causal and not hardware: it sees the whole frame and the answer.
"""

from __future__ import annotations

import numpy as np

from ridgeflow.golden.obstacle.model import (ObstacleFrame, _FloatRowGeometry, _Smoother,
                                             _check_input)
from ridgeflow.golden.obstacle.prefilter import prefilter_float

__all__ = ["OracleGroundDetector"]


class OracleGroundDetector(_FloatRowGeometry):
    """The design's threshold and smoothing on a ground model fitted to the true floor.

    Parameters
    ----------
    camera : Camera
    width, height : int
        Image size.
    params : ObstacleParams, optional
        The design's parameters (the defaults when omitted); the fields the
        ground model replaces (gate, slope decay, noise decay and seed,
        consistency, re-acquisition) are not used.
    """

    kind = "oracle"

    def reset(self):
        self.smooth = _Smoother(self.p)

    def step(self, v, valid, obstacle) -> ObstacleFrame:
        """One frame: ``v`` (H, W) px/frame, ``valid`` (H, W) bool, and the ground
        truth's ``obstacle`` mask (H, W) bool (the pixels the fit leaves out)."""
        p, H, W, x, s = self.p, self.H, self.W, self.x, self.s
        v, valid = _check_input(v, valid, (H, W), False)
        v = v.astype(np.float64)
        if p.prefilter_taps != (1,):
            v = prefilter_float(v, p.prefilter_taps)      # the design's pre-filter, as before it
        obstacle = np.asarray(obstacle)
        if obstacle.shape != (H, W):
            raise ValueError(f"the obstacle mask must be {W}x{H}, got "
                             f"{obstacle.shape[1] if obstacle.ndim == 2 else '?'}x"
                             f"{obstacle.shape[0] if obstacle.ndim else '?'}")
        ref = valid & ~obstacle.astype(bool)
        n = ref.sum(1)
        usable = n >= 2
        nz = np.maximum(n, 1)
        xm = (ref * x[None, :]).sum(1) / nz
        vm = np.where(ref, v, 0.0).sum(1) / nz
        dx = np.where(ref, x[None, :] - xm[:, None], 0.0)
        dv = np.where(ref, v - vm[:, None], 0.0)
        num = float((s * (dx * dv).sum(1))[usable].sum())
        den = float((s * s * (dx * dx).sum(1))[usable].sum())
        rho = num / den if den > 0 else 0.0
        offset = np.where(usable, vm - rho * s * xm, 0.0)
        sg = np.where(self.floor, 1.0, -1.0)[:, None]
        residual = sg * (v - offset[:, None] - rho * s[:, None] * x[None, :])
        noise = np.where(usable, 2 * np.where(ref, np.maximum(-residual, 0.0), 0.0).sum(1) / nz,
                         0.0)
        norm = np.where(self.floor,
                        p.parallax_scale * np.maximum(offset, 0.0) + p.sigma_px
                        + p.noise_scale * noise,
                        p.sigma_px + p.sky_noise_scale * noise)
        enabled = usable & np.where(
            self.floor, (p.parallax_min == 0) | (offset > p.parallax_min * noise),
            p.no_floor_rows == "motion")
        cand = valid & enabled[:, None] & (residual > p.threshold * norm[:, None])
        mask, maj = self.smooth(cand, valid, np.ones(H, bool))
        rows = {"offset": offset, "noise": noise, "norm": norm, "enabled": enabled,
                "slope": rho * s, "n_reference": n}
        return ObstacleFrame(mask, cand, maj, residual, -rho * self.camera.focal_px, None, rows,
                             raw={"rho": rho})
