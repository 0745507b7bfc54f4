"""What the whole sensor must output, from the golden models: flow and obstacle mask per frame.

For input frames (as the input guard completes them) and their bad flags:

* flow frame ``k`` is the integer flow model on frames ``k - n + 1 .. k``
  (``n = cfg.frames_needed``), valid cleared when ``k < n - 1`` (start-up)
  or when any frame of that window is bad (as :class:`ridgeflow.golden.flow.model.FlowStages`;
  :func:`ridgeflow.sim.harness.expected.sensor_expected_words` packs it into the words the
  flow core emits);
* mask frame ``k`` is :class:`ridgeflow.golden.obstacle.model.IntegerObstacleModel` stepped
  over every flow frame's ``v`` and valid flag (an invalid flow frame is a
  frame without valid pixels), with ``obstacle`` ANDed with ``valid`` and
  ``valid`` cleared when ``k < w - 1`` or any frame of ``k - w + 1 .. k`` is
  bad, ``w = n + temporal_frames`` (:meth:`ridgeflow.hdl.sensor.core.Sensor.mask_window`).

The hardware clears a damaged frame's flow from the moment the guard sees
the damage; pixels sent before were computed from undamaged rows.  Such a
partly valid flow frame can only change the masks inside the damaged
frame's mask window, which are invalid anyway, so the reference treats the
whole flow frame as invalid.
"""

from __future__ import annotations

import numpy as np

from ridgeflow.golden.flow.model import FlowModel
from ridgeflow.golden.obstacle.model import IntegerObstacleModel, ObstacleParams

__all__ = ["expected_sensor_outputs"]


def expected_sensor_outputs(frames, bad, cfg, camera=None, params: ObstacleParams | None = None):
    """Per input frame: ``{"flow": FlowStages or None (start-up), "flow_valid": bool,
    "mask": (H, W) bool or None, "mask_pixel_valid": (H, W) bool, "mask_valid":
    bool (the frame's window is whole), "rho", "speed_k"}`` (the mask entries
    only with a camera)."""
    n = cfg.frames_needed
    model = FlowModel(cfg)
    params = params or ObstacleParams()
    det = None
    if camera is not None:
        h, w = np.asarray(frames[0]).shape
        det = IntegerObstacleModel(camera, w, h, params)
    mask_window = n + params.temporal_frames
    out = []
    for k in range(len(frames)):
        item = {"flow": None, "flow_valid": False, "mask": None, "mask_pixel_valid": None,
                "mask_valid": False, "rho": None, "speed_k": None}
        v = valid = None
        if k >= n - 1:
            st = model.flow(frames[k - n + 1:k + 1])
            if any(bad[k - n + 1:k + 1]):
                st.valid[:] = False
            item["flow"] = st
            item["flow_valid"] = bool(st.valid.any())
            v, valid = st.flow[..., 1], st.valid
        if det is not None:
            if v is None:
                v = np.zeros(np.asarray(frames[0]).shape, np.int64)
                valid = np.zeros(v.shape, bool)
            r = det.step(np.asarray(v, np.int64), valid)
            ok = k >= mask_window - 1 and not any(bad[max(0, k - mask_window + 1):k + 1])
            item["mask"] = r.mask & ok
            item["mask_pixel_valid"] = valid & ok
            item["mask_valid"] = ok
            item["rho"], item["speed_k"] = r.raw["rho"], r.raw["speed_k"]
        out.append(item)
    return out
