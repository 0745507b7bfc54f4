"""FrameValidity against a reference of its contract, with input gaps and back-pressure.

The reference (:func:`frame_validity_reference`) numbers the output frames as the input
guard does (the first frame after reset is number 1, mod 32) and clears ``valid`` on a
pixel of frame ``k`` when ``k < window`` (start-up) or when ``bad_frames`` marks any of
the numbers ``k - window + 1 .. k``.  ``bad_frames`` changes at chosen pixels (also
inside a frame: pixels before the change keep their ``valid``); the bench changes it
only once every earlier pixel has left the block, so the pixel a change applies from is
exact.
"""

import numpy as np
import pytest
from amaranth.hdl import unsigned
from amaranth.lib import data
from amaranth.sim import Simulator

from ridgeflow.hdl.sensor.frame_guard import FRAME_NUMBERS
from ridgeflow.hdl.sensor.frame_validity import FrameValidity
from ridgeflow.sim.harness.pysim_stream import stream_sink, stream_source

SHAPE = data.StructLayout({"v": unsigned(8), "valid": 1})


def frame_validity_reference(pixels, changes, window):
    """The output pixels: ``pixels`` (payload dicts) with ``valid`` cleared where the
    window of the pixel's frame is not whole; ``changes`` ``{pixel index: bad_frames}``
    (the value from that pixel on; index 0 holds the first)."""
    out, frame, bad = [], 0, 0
    for k, p in enumerate(pixels):
        bad = changes.get(k, bad)
        frame += p["sof"]
        numbers = [(frame - d) % FRAME_NUMBERS for d in range(window)]
        ok = frame >= window and not any(bad >> n & 1 for n in numbers)
        out.append({**p, "data": {**p["data"], "valid": p["data"]["valid"] & int(ok)}})
    return out


def rtl_frame_validity(pixels, changes, window, stall, seed, shape=SHAPE):
    """The block's output pixels (payload dicts) on ``pixels``, ``bad_frames`` set to
    ``changes[k]`` before pixel ``k`` enters (once the block has emptied)."""
    dut = FrameValidity(shape, window)
    cuts = sorted(changes)
    segments = [(changes[a], pixels[a:b]) for a, b in zip(cuts, cuts[1:] + [len(pixels)])]
    rng_in, rng_out = np.random.default_rng([seed, 1]), np.random.default_rng([seed, 2])
    state = {"taken": 0, "out": []}

    async def source(ctx):
        for k, (bad, seg) in enumerate(segments):
            while state["taken"] < k:
                await ctx.tick()
            ctx.set(dut.bad_frames, bad)
            await stream_source(ctx, dut.i, seg, rng_in, stall)

    async def sink(ctx):
        for k, (_, seg) in enumerate(segments):
            state["out"] += await stream_sink(ctx, dut.o, len(seg), rng_out, stall,
                                              timeout=20 * len(seg) + 100)
            state["taken"] = k + 1

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(source, background=True)
    sim.add_testbench(sink)
    sim.run()
    return state["out"]


def frames(sizes, seed):
    """Pixel payloads of frames of ``sizes`` ((w, h) each), random data and valid flags."""
    rng = np.random.default_rng(seed)
    out = []
    for w, h in sizes:
        for y in range(h):
            for x in range(w):
                out.append({"data": {"v": int(rng.integers(0, 256)),
                                     "valid": int(rng.random() < 0.8)},
                            "sof": int(x == 0 and y == 0), "eol": int(x == w - 1)})
    return out


def starts(sizes):
    """Index of each frame's first pixel."""
    return list(np.cumsum([0] + [w * h for w, h in sizes])[:-1])


SIZES = [(3, 2), (1, 1), (4, 3), (2, 2), (5, 1), (3, 3)] * 2
# Frames numbered 1..12: bits of those numbers, set at frame starts and inside frames.
FRAME_STARTS = starts(SIZES)
CASES = {
    "clean": {0: 0},
    "one_bad_frame": {0: 0, FRAME_STARTS[4]: 1 << 5},
    "damage_inside_a_frame": {0: 0, FRAME_STARTS[6] + 5: 1 << 7, FRAME_STARTS[9]: 0},
    "bad_before_reset_numbers": {0: (1 << 0) | (1 << 31) | (1 << 30)},
    "every_other_number": {0: 0x55555555, FRAME_STARTS[8]: 0},
}


@pytest.mark.parametrize("window", [1, 3, 5])
@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("stall", [0.0, 0.3])
def test_frame_validity_matches_reference(case, window, stall):
    pixels = frames(SIZES, seed=window)
    ref = frame_validity_reference(pixels, CASES[case], window)
    assert rtl_frame_validity(pixels, CASES[case], window, stall, seed=11) == ref
    assert any(p["data"]["valid"] for p in ref)
    # the start-up frames are invalid, and a bad number reaches the frames after it
    assert not any(p["data"]["valid"] for p in ref[:FRAME_STARTS[window - 1]])


def test_frame_numbers_wrap_around_the_ring():
    """40 one-pixel frames: numbers 1..31, 0, 1, ...; a bad number 2 invalidates the
    frames numbered 2..4 (window 3) in both laps of the ring."""
    sizes = [(1, 1)] * 40
    pixels = frames(sizes, seed=2)
    for p in pixels:
        p["data"]["valid"] = 1
    changes = {0: 1 << 2}
    ref = frame_validity_reference(pixels, changes, 3)
    got = rtl_frame_validity(pixels, changes, 3, 0.3, seed=4)
    assert got == ref
    invalid = [k + 1 for k, p in enumerate(got) if not p["data"]["valid"]]
    assert invalid == [1, 2, 3, 4, 34, 35, 36]


def test_window_is_checked():
    with pytest.raises(ValueError, match=r"^window must be in \[1, 30\], not 31$"):
        FrameValidity(SHAPE, 31)
    with pytest.raises(ValueError, match=r"^window must be in \[1, 30\], not 0$"):
        FrameValidity(SHAPE, 0)


def test_a_confidence_field_is_cleared_with_the_window():
    """A shape with ``confidence`` (the flow word's): cleared on the frames whose window
    is not whole, as ``valid``; kept on the others."""
    shape = data.StructLayout({"v": unsigned(8), "valid": 1, "confidence": 4})
    pixels = frames(SIZES, seed=6)
    rng = np.random.default_rng(7)
    for p in pixels:
        p["data"]["confidence"] = int(rng.integers(1, 16)) if p["data"]["valid"] else 0
    changes = CASES["one_bad_frame"]
    ref = frame_validity_reference(pixels, changes, 3)
    for p, q in zip(ref, pixels):
        numbers_ok = p["data"]["valid"] == q["data"]["valid"]
        p["data"]["confidence"] = q["data"]["confidence"] if numbers_ok else 0
    got = rtl_frame_validity(pixels, changes, 3, 0.3, seed=5, shape=shape)
    assert got == ref
    kept = [p["data"]["confidence"] for p in got if p["data"]["valid"]]
    assert kept and all(c >= 1 for c in kept)
    assert all(p["data"]["confidence"] == 0 for p in got if not p["data"]["valid"])
