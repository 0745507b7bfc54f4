"""FrameGuard against ridgeflow.golden.sensor.frame_guard on malformed streams, with stalls."""

import pytest
from amaranth.hdl import unsigned
from amaranth.sim import Simulator

from ridgeflow.golden.sensor.frame_guard import guard_frames
from ridgeflow.hdl.sensor.frame_guard import FrameGuard
from ridgeflow.sim.harness.stall import StallPattern


def stream(frames):
    out = []
    for f in frames:
        for y, r in enumerate(f):
            for x, d in enumerate(r):
                out.append((d, int(x == 0 and y == 0), int(x == len(r) - 1)))
    return out


def frame(w, h, base):
    return [[(base + 7 * y + x) % 256 for x in range(w)] for y in range(h)]


W, H = 6, 4


def damaged_streams():
    good = [frame(W, H, 10 * k) for k in range(3)]
    s = stream(good)
    cases = {"clean": s}
    short = stream(good[:1]) + stream([frame(W, H, 50)])[:W + 2]
    short[-1] = (short[-1][0], 0, 1)                        # row 1 ends after 2 pixels
    short += stream([frame(W, H, 50)])[2 * W:] + stream(good[2:])
    cases["short_line"] = short
    long = stream(good[:1])
    f = frame(W + 3, H, 60)
    f[1][W - 1] = 99
    long += [(d, int(x == 0 and y == 0), int(x == W + 2)) for y, r in enumerate(f)
             for x, d in enumerate(r)]
    cases["long_line"] = long + stream(good[1:])
    missing = stream(good[:1]) + [(d, 0, e) for d, _, e in stream([frame(W, H, 80)])]
    cases["missing_sof"] = missing + stream(good[1:])
    early = stream(good[:1]) + stream([frame(W, H, 90)])[:W * 2 + 3] + stream(good[1:])
    cases["early_end"] = early
    cases["long_last_row"] = stream(good[:1]) + [
        (d, int(x == 0 and y == 0), int(x == (W + 1 if y == H - 1 else W - 1)))
        for y in range(H) for x, d in enumerate(list(range(W + 2)) if y == H - 1
                                                  else list(range(W)))] + stream(good[1:])
    return cases


def rtl_guard(pixels, stall, seed, W=W, H=H):
    dut = FrameGuard(unsigned(8), 16, 16)
    pat = StallPattern(stall, stall, seed)
    out, bad = [], []

    async def bench(ctx):
        ctx.set(dut.width, W)
        ctx.set(dut.height, H)
        k = c = idle = 0
        while idle < 200:
            valid = int(k < len(pixels) and not pat.gap(c))
            if valid:
                d, sof, eol = pixels[k]
                ctx.set(dut.i.payload, {"data": d, "sof": sof, "eol": eol})
            ctx.set(dut.i.valid, valid)
            ready = int(not pat.hold(c))
            ctx.set(dut.o.ready, ready)
            _, _, iready, ovalid, op, num, bads = await ctx.tick().sample(
                dut.i.ready, dut.o.valid, dut.o.payload, dut.frame_number, dut.bad_frames)
            if valid and iready:
                k += 1
            if ovalid and ready:
                out.append((op.data, op.sof, op.eol))
                if op.eol and len(out) % W == 0 and (len(out) // W) % H == 0:
                    bad.append(bool((bads >> num) & 1))
                idle = 0
            else:
                idle += 1
            c += 1

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    frames = [[[out[(f * H + y) * W + x][0] for x in range(W)] for y in range(H)]
              for f in range(len(out) // (W * H))]
    for idx, (d, sof, eol) in enumerate(out):
        x = idx % W
        assert sof == int(idx % (W * H) == 0) and eol == int(x == W - 1)
    return frames, bad


@pytest.mark.parametrize("case", list(damaged_streams()))
@pytest.mark.parametrize("stall", [0.0, 0.3])
def test_guard_matches_reference(case, stall):
    pixels = damaged_streams()[case]
    ref = guard_frames(pixels, W, H)
    assert rtl_guard(pixels, stall, seed=3) == ref
    assert any(ref[1]) == (case != "clean")
    assert len(ref[0]) >= 3


# Frames of one and two rows or columns: the guard's end-of-row and end-of-frame flags
# are registered one pixel ahead, and the first pixel of a frame decides them from the
# size it samples.
@pytest.mark.parametrize("size", [(1, 1), (1, 2), (1, 3), (2, 1), (3, 1), (2, 2), (2, 5), (5, 2)])
@pytest.mark.parametrize("stall", [0.0, 0.3])
def test_guard_on_small_frames(size, stall):
    w, h = size
    good = [frame(w, h, 10 * k) for k in range(3)]
    cases = {"clean": stream(good),
             "missing_sof": stream(good[:1]) + [(d, 0, e) for d, _, e in stream(good[1:2])]
             + stream(good[1:]),
             "early_end": stream(good[:1]) + stream(good[1:2])[:w * h - 1] + stream(good[1:])}
    for name, pixels in cases.items():
        ref = guard_frames(pixels, w, h)
        assert rtl_guard(pixels, stall, seed=5, W=w, H=h) == ref, name
        assert any(ref[1]) == (name != "clean") or w * h == 1, name
