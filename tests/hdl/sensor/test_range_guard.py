"""The sensor's range guard in Amaranth's simulator: the ``clamped`` bit of the flow
stream and the ``flow_clamped`` register (the clamped pixels of the last flow frame),
bit for bit against the integer model, on a texture moving 11 px/frame, with stalls."""

import cv2
import numpy as np
from amaranth.hdl import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.sensor.reference import expected_sensor_outputs
from ridgeflow.hdl.sensor.core import Sensor
from ridgeflow.sim.harness.expected import flow_words
from ridgeflow.sim.harness.pysim_backend import run_frames
from ridgeflow.sim.harness.stall import StallPattern

CFG = CONFIGS["paper"]
W, H = 28, 12


class SensorWithRegisters(wiring.Component):
    """The sensor's video and flow streams as a stage top (i, o); :attr:`flow_clamped`
    is the register file's ``flow_clamped`` input (what a read of the register returns),
    known once the simulator has elaborated the design."""

    def __init__(self, sensor):
        self.sensor = sensor
        sensor._MustUse__silence = True         # elaborated here, by hand
        self.flow_clamped = None
        super().__init__({"i": In(sensor.video.signature.flip()),
                          "o": Out(sensor.flow.signature)})

    def elaborate(self, platform):
        m = Module()
        inner = self.sensor.elaborate(platform)
        self.flow_clamped = inner.submodules.regs.flow_clamped
        m.submodules.sensor = inner
        wiring.connect(m, wiring.flipped(self.i), self.sensor.video)
        wiring.connect(m, self.sensor.flow, wiring.flipped(self.o))
        return m


def fast_frames(n, du=11.0, dv=-2.0, seed=3):
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (H + 200, W + 200)), (0, 0), 6.0)
    base = (base - base.min()) / np.ptp(base) * 230 + 10
    return [np.clip(cv2.warpAffine(base, np.float32([[1, 0, du * k - 100],
                                                      [0, 1, dv * k - 100]]), (W, H)),
                    0, 255).astype(np.uint8) for k in range(n)]


def test_flow_clamped_register_and_bit_match_the_model():
    frames = fast_frames(CFG.frames_needed + 2)
    top = SensorWithRegisters(Sensor(CFG, W, H, store="onchip"))
    latched = []        # the register at the start of each flow frame after the first

    def watch(sim, top):
        async def monitor(ctx):
            async for _, _, valid, ready, sof, count in ctx.tick().sample(
                    top.o.valid, top.o.ready, top.o.payload.sof, top.flow_clamped):
                if valid and ready and sof:
                    latched.append(count)
        sim.add_testbench(monitor, background=True)

    outs, _ = run_frames(top, frames, StallPattern(0.2, 0.2, 7), vblank=10, extra_setup=watch)
    exp = expected_sensor_outputs(frames, [False] * len(frames), CFG)
    full = [k for k, it in enumerate(exp) if it["flow"] is not None]
    assert len(outs) == len(frames) and len(full) == 3
    for k in full:
        assert (outs[k] == flow_words(exp[k]["flow"], CFG)).all(), k
    # latched[j] is read at the first pixel of flow frame j + 1: the count of frame j
    assert latched[0] == 0                       # before the first flow frame ended
    counts = [exp[k]["flow"].clamped_count for k in full]
    assert [latched[k + 1] for k in full[:-1]] == counts[:-1]
    assert all(c > 0.05 * W * H for c in counts), counts
