"""The sensor top (on-chip stores) in Amaranth's simulator: bit-exact flow,
start-up frames invalid, damaged frames invalidate their windows, recovery."""

import numpy as np
import pytest
from amaranth.hdl import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.sensor.frame_guard import guard_frames
from ridgeflow.hdl.sensor.core import Sensor
from ridgeflow.hdl.stream.window import vertical_window_read_latency
from ridgeflow.sim.harness.pysim_backend import run_frames
from ridgeflow.sim.harness.expected import sensor_expected_words
from ridgeflow.sim.harness.stall import StallPattern

CFG = CONFIGS["paper"]
W, H = 28, 12


class SensorAsStage(wiring.Component):
    """The sensor's video and flow streams as a stage top (i, o) for the harness."""

    def __init__(self, sensor):
        self.sensor = sensor
        super().__init__({"i": In(sensor.video.signature.flip()),
                          "o": Out(sensor.flow.signature)})

    def elaborate(self, platform):
        m = Module()
        m.submodules.sensor = self.sensor
        wiring.connect(m, wiring.flipped(self.i), self.sensor.video)
        wiring.connect(m, self.sensor.flow, wiring.flipped(self.o))
        return m


def frames_moving(n, seed=0):
    import cv2
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (H + 20, W + 20)), (0, 0), 1.2)
    base = (base - base.min()) / np.ptp(base) * 230 + 10
    return [np.clip(cv2.warpAffine(base, np.float32([[1, 0, 0.6 * k - 10],
                                                      [0, 1, -0.3 * k - 10]]), (W, H)),
                    0, 255).astype(np.uint8) for k in range(n)]


def expected(frames, bad):
    """Expected output words per output frame (all frames: start-up ones all invalid)."""
    return {k: it["flow"] for k, it in enumerate(sensor_expected_words(frames, bad, CFG))}


def check(outs, exp):
    from ridgeflow.sim.payload_codec import unpack
    from ridgeflow.hdl.flow.pipeline import flow_layout
    assert len(outs) == len(exp)
    for k, e in exp.items():
        if e is None:
            assert not unpack(outs[k], flow_layout(CFG))["valid"].any(), k
        else:
            assert (outs[k] == e).all(), k


@pytest.mark.parametrize("stall", [0.0, 0.3])
def test_sensor_clean_stream(stall):
    frames = frames_moving(8)
    top = SensorAsStage(Sensor(CFG, W, H, store="onchip"))
    outs, stats = run_frames(top, frames, StallPattern(stall, stall, 5), vblank=10)
    check(outs, expected(frames, [False] * len(frames)))
    if stall == 0:
        assert stats["input_stall_cycles"] == 0


def test_sensor_recovers_from_damaged_frames():
    frames = frames_moving(16, seed=1)
    pix = []
    for k, f in enumerate(frames):
        for y in range(H):
            for x in range(W):
                pix.append((int(f[y, x]), int(x == 0 and y == 0), int(x == W - 1)))
    # Frame 7: row 3 cut short (11 pixels); frame 8: ends early after 5 rows.
    start7 = 7 * W * H
    del pix[start7 + 3 * W + 10:start7 + 4 * W - 1]
    start8 = start7 + W * H - (W - 11)
    del pix[start8 + 5 * W:start8 + W * H]
    repaired, bad = guard_frames(pix, W, H)
    assert bad == [False] * 7 + [True, True] + [False] * 7
    # Feed the damaged stream as one long "frame" row by row is not possible with the
    # frame harness; drive raw payload words instead.
    from ridgeflow.sim.harness.pysim_backend import run_words
    top = SensorAsStage(Sensor(CFG, W, H, store="onchip"))
    outs, _ = run_words(top, pix, n_out=len(repaired) * W * H, vblank_after=W * 10)
    check(outs, expected([np.array(f, np.uint8) for f in repaired], bad))


# --------------------------------------------------------------------------
# With the obstacle pipeline: the mask stream
# --------------------------------------------------------------------------

from ridgeflow.golden.obstacle.model import Camera, ObstacleParams  # noqa: E402

MW, MH = 32, 20             # the flow's valid interior is 16 x 4
CAMERA = Camera(focal_px=35.0, cx=15.5, cy=9.5, height_m=1.0, pitch_deg=12.0)
OBSTACLE_PARAMS = ObstacleParams(spatial_size=3, spatial_width=9, spatial_min=14)


class SensorMaskAsStage(wiring.Component):
    """The sensor's video in and mask out as a stage top; the flow output always ready."""

    def __init__(self, sensor):
        self.sensor = sensor
        super().__init__({"i": In(sensor.video.signature.flip()),
                          "o": Out(sensor.mask.signature)})

    def elaborate(self, platform):
        m = Module()
        m.submodules.sensor = self.sensor
        wiring.connect(m, wiring.flipped(self.i), self.sensor.video)
        wiring.connect(m, self.sensor.mask, wiring.flipped(self.o))
        m.d.comb += self.sensor.flow.ready.eq(1)
        return m


def cv2_resize(frame):
    import cv2
    return cv2.resize(frame, (MW, MH), interpolation=cv2.INTER_LINEAR)


def check_masks(outs, exp):
    assert len(outs) == len(exp)
    n_valid = 0
    for k, e in enumerate(exp):
        got = np.asarray(outs[k], np.int64)
        assert ((got & 1).astype(bool) == e["mask"]).all(), k
        assert (((got >> 1) & 1).astype(bool) == e["mask_pixel_valid"]).all(), k
        n_valid += e["mask_valid"]
    return n_valid


@pytest.mark.parametrize("read_latency", [2, 1])
def test_sensor_masks_match_the_golden_models(read_latency):
    # read_latency 1: the vertical windows of the Virtex builds (ridgeflow synth)
    frames = [cv2_resize(f) for f in frames_moving(12, seed=2)]
    with vertical_window_read_latency(read_latency):
        sensor = Sensor(CFG, MW, MH, store="onchip", camera=CAMERA,
                        obstacle_params=OBSTACLE_PARAMS)
        assert sensor.mask_window() == CFG.frames_needed + 3
        outs, _ = run_frames(SensorMaskAsStage(sensor), frames, StallPattern(0.2, 0.2, 3),
                             vblank=10)
    exp = sensor_expected_words(frames, [False] * len(frames), CFG, CAMERA, OBSTACLE_PARAMS)
    assert check_masks(outs, exp) == 12 - sensor.mask_window() + 1
    assert any(e["mask_pixel_valid"].any() for e in exp)
