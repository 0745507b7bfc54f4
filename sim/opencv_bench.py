"""OpenCV's Farneback and DIS beside ours on Yosemite (``ridgeflow bench-opencv``).

Every method is scored exactly as ``ridgeflow eval yosemite`` scores ours
(:func:`ridgeflow.golden.flow.metrics.score`, the sky of ``yos9_gt.flo`` and an 8-pixel
border excluded, 100 % density):

- OpenCV Farneback on yos9 -> yos10 with fixed parameters
  (:data:`FARNEBACK`: pyr_scale 0.5, levels 3, winsize 15, iterations 3,
  poly_n 5, poly_sigma 1.2, flags 0);
- OpenCV DIS (``cv2.DISOpticalFlow_create``) presets ultrafast, fast and
  medium on yos9 -> yos10;
- ours: the integer golden model of ``paper`` and ``improved`` on the frames
  the configuration needs, centred on yos9.

Time per frame: OpenCV, the median of ``--repeat`` calls on one frame pair
(after one warm-up call); ours, the golden model (numpy) in a running
sequence (one new derivative set and one flow field per frame), the mean
over the Yosemite sequence after start-up.  The hardware rate at 100 MHz,
one pixel per clock with 10 lines of vertical blanking per frame, is
``100e6 / (W * H + 10 * W)`` frames/s.
"""

from __future__ import annotations

import platform
import time

import numpy as np

from ridgeflow.golden.flow.config import get_config
from ridgeflow.golden.io.flo import read_flo
from ridgeflow.golden.flow.metrics import score, yosemite_mask
from ridgeflow.golden.flow.model import FlowModel

from ridgeflow.sim.sequences import BUNDLED, load_frames

#: OpenCV Farneback parameters (fixed for the comparison).

__all__ = ["FARNEBACK", "DIS_PRESETS", "OUR_CONFIGS", "CLOCK_HZ", "VBLANK_LINES", "HW_SIZES", "farneback_flow", "dis_flow", "hardware_fps", "bench_opencv"]


#: OpenCV Farneback parameters (fixed for the comparison).
FARNEBACK = {"pyr_scale": 0.5, "levels": 3, "winsize": 15, "iterations": 3,
             "poly_n": 5, "poly_sigma": 1.2, "flags": 0}


DIS_PRESETS = ("ultrafast", "fast", "medium")


OUR_CONFIGS = ("paper", "improved")


CLOCK_HZ = 100e6


VBLANK_LINES = 10


HW_SIZES = ((316, 252), (640, 480))


def farneback_flow(f0, f1):
    import cv2
    p = FARNEBACK
    return cv2.calcOpticalFlowFarneback(f0, f1, None, p["pyr_scale"], p["levels"],
                                        p["winsize"], p["iterations"], p["poly_n"],
                                        p["poly_sigma"], p["flags"])


def dis_flow(f0, f1, preset):
    import cv2
    code = {"ultrafast": cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST,
            "fast": cv2.DISOPTICAL_FLOW_PRESET_FAST,
            "medium": cv2.DISOPTICAL_FLOW_PRESET_MEDIUM}[preset]
    return cv2.DISOpticalFlow_create(code).calc(f0, f1, None)


def hardware_fps(width, height, clock_hz=CLOCK_HZ, vblank_lines=VBLANK_LINES) -> float:
    """Frames/s at one pixel per clock: ``clock / (W*H + vblank_lines*W)``."""
    return clock_hz / (width * height + vblank_lines * width)


def _yosemite():
    frames, names = load_frames("yosemite")
    gt = read_flo(BUNDLED["yosemite"]["gt"])
    return frames, names.index(BUNDLED["yosemite"]["at"]), gt, yosemite_mask(gt)


def _scores(flow, gt, mask):
    s = score(flow, gt, mask=mask, border=BUNDLED["yosemite"]["border"])
    return {k: s[k] for k in ("aae_deg", "aae_std_deg", "epe_px", "pixels")}


def _timed(fn, repeat):
    fn()                                     # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, float(np.median(times))


def _golden(name, frames, at, gt, mask):
    cfg = get_config(name)
    half = cfg.frames_needed // 2
    flow = FlowModel(cfg, "fixed").flow(frames[at - half:at + half + 1])
    stamps = []
    for _ in FlowModel(cfg, "fixed").run(frames):
        stamps.append(time.perf_counter())
    per_frame = (stamps[-1] - stamps[0]) / (len(stamps) - 1)
    return flow.flow_px, per_frame, len(stamps) - 1


def bench_opencv(repeat=5) -> dict:
    import cv2
    frames, at, gt, mask = _yosemite()
    f0, f1 = frames[at], frames[at + 1]
    h, w = f0.shape
    rows = []
    flow, sec = _timed(lambda: farneback_flow(f0, f1), repeat)
    rows.append({"method": "opencv_farneback", "frames": "yos9->yos10",
                 "params": dict(FARNEBACK), **_scores(flow, gt, mask),
                 "seconds_per_frame": sec})
    for preset in DIS_PRESETS:
        flow, sec = _timed(lambda p=preset: dis_flow(f0, f1, p), repeat)
        rows.append({"method": f"opencv_dis_{preset}", "frames": "yos9->yos10",
                     **_scores(flow, gt, mask), "seconds_per_frame": sec})
    for name in OUR_CONFIGS:
        cfg = get_config(name)
        flow, sec, n = _golden(name, frames, at, gt, mask)
        half = cfg.frames_needed // 2
        rows.append({"method": f"ridgeflow_{name}_fixed",
                     "frames": f"yos{9 - half}..yos{9 + half}",
                     **_scores(flow, gt, mask), "seconds_per_frame": sec,
                     "timed_frames": n})
    hw = [{"width": W, "height": H, "clock_hz": CLOCK_HZ, "vblank_lines": VBLANK_LINES,
           "fps": hardware_fps(W, H)} for W, H in HW_SIZES]
    return {
        "machine": f"{platform.processor() or platform.machine()}, "
                   f"{__import__('os').cpu_count()} cores, "
                   f"{platform.python_implementation()} {platform.python_version()}",
        "opencv": cv2.__version__, "opencv_threads": cv2.getNumThreads(),
        "frame_size": [w, h], "repeat": repeat,
        "results": rows,
        "hardware": hw,
        "hardware_formula": "fps = 100e6 / (W*H + 10*W): one pixel per clock at 100 MHz, "
                            "10 lines of vertical blanking per frame (paper and improved)",
    }
