# amaranth: UnusedElaboratable=no
"""HorizontalWindow / VerticalWindow against a numpy reference."""

import re

import numpy as np
import pytest
from amaranth.back import rtlil
from amaranth.hdl import signed, unsigned
from amaranth.lib import data

from ridgeflow.hdl.stream.fir import FIR1D
from ridgeflow.hdl.stream.window import (HorizontalWindow, VerticalWindow, default_read_latency,
                                         vertical_window_read_latency)
from ridgeflow.sim.harness.pysim_stream import (frames_to_payloads, payloads_to_frames, ready_is_registered,
                              record_transfers, run_stream)

STALLS = [(0.0, 0.0), (0.3, 0.3)]
RGB = data.StructLayout({"x": signed(8), "y": signed(8), "t": signed(8)})


def ref_window(frames, taps, direction):
    """Edge-replicated windows of every pixel, as pixel payloads (plain data)."""
    r = taps // 2
    out = []
    for frame in frames:
        h, w = len(frame), len(frame[0])
        for y in range(h):
            for x in range(w):
                if direction == "x":
                    win = [frame[y][min(max(x - r + i, 0), w - 1)] for i in range(taps)]
                else:
                    win = [frame[min(max(y - r + i, 0), h - 1)][x] for i in range(taps)]
                out.append({"data": win, "sof": int(x == 0 and y == 0), "eol": int(x == w - 1)})
    return out


def make_dut(direction, shape, taps, max_width=16, max_height=12, lockstep=False,
             read_latency=2):
    if direction == "x":
        return HorizontalWindow(shape, taps, max_width, lockstep=lockstep)
    return VerticalWindow(shape, taps, max_width, max_height, lockstep=lockstep,
                          read_latency=read_latency)


def rtl_window(frames, taps, direction, shape=unsigned(8), stall=(0.0, 0.0), seed=0,
               max_width=16, max_height=12, lockstep=False, read_latency=2, **kwargs):
    dut = make_dut(direction, shape, taps, max_width, max_height, lockstep, read_latency)
    geo = {} if direction == "x" else {"width": dut.width, "height": dut.height}
    payloads, sideband = frames_to_payloads(frames, **geo)
    return run_stream(dut, payloads, len(payloads), *stall, seed=seed, sideband=sideband,
                      **kwargs)


def random_frames(sizes, shape=unsigned(8), seed=0):
    rng = np.random.default_rng(seed)
    frames = []
    for w, h in sizes:
        if isinstance(shape, data.StructLayout):
            frames.append([[{k: int(rng.integers(-128, 128)) for k in shape.members}
                            for _ in range(w)] for _ in range(h)])
        else:
            lo, hi = (-(1 << (shape.width - 1)), 1 << (shape.width - 1)) if shape.signed \
                else (0, 1 << shape.width)
            frames.append(rng.integers(lo, hi, (h, w)).tolist())
    return frames


# (taps, [(width, height), ...]) -- several frames in a row with different sizes,
# including the minimum frame 1 x 1 and frames smaller than the window.
CASES = [
    (1, [(4, 3)]),
    (3, [(1, 1)]),
    (3, [(1, 5)]),
    (3, [(5, 1)]),
    (3, [(2, 2), (3, 3)]),
    (3, [(7, 5), (9, 4)]),
    (5, [(1, 1), (1, 1), (2, 1)]),
    (5, [(3, 2)]),
    (5, [(7, 5), (9, 4), (7, 5)]),
    (5, [(16, 12)]),
    (7, [(2, 9), (6, 3)]),
    (7, [(11, 7)]),
    # Wide windows (the tensor and velocity passes of ``improved``): every height
    # from 1 to past the window, so that both edges meet in one window.
    (11, [(1, 1), (3, 2), (4, 5), (2, 6), (5, 10), (6, 12), (3, 3)]),
    (15, [(2, 7), (5, 12), (1, 3), (4, 8)]),
]


@pytest.mark.parametrize("direction", ["x", "y"])
@pytest.mark.parametrize("taps, sizes", CASES)
@pytest.mark.parametrize("stall", STALLS)
def test_window(direction, taps, sizes, stall):
    frames = random_frames(sizes, seed=taps)
    got = rtl_window(frames, taps, direction, stall=stall, seed=len(sizes))
    assert got == ref_window(frames, taps, direction)
    # The flags describe exactly the input frames.
    assert [np.shape(f) for f in payloads_to_frames(got)] == [(h, w, taps) for w, h in sizes]


@pytest.mark.parametrize("direction", ["x", "y"])
@pytest.mark.parametrize("stall", STALLS)
@pytest.mark.parametrize("seed", [1, 2])
def test_signed_struct_data(direction, stall, seed):
    frames = random_frames([(5, 4), (3, 6)], RGB, seed)
    got = rtl_window(frames, 3, direction, shape=RGB, stall=stall, seed=seed)
    assert got == ref_window(frames, 3, direction)


@pytest.mark.parametrize("lockstep", [False, True])
@pytest.mark.parametrize("direction", ["x", "y"])
@pytest.mark.parametrize("stall", [(0.5, 0.0), (0.0, 0.5), (0.8, 0.8)])
def test_heavy_stalls(direction, stall, lockstep):
    frames = random_frames([(6, 4), (1, 2), (4, 3)], signed(8), 9)
    got = rtl_window(frames, 5, direction, shape=signed(8), stall=stall, seed=4,
                     lockstep=lockstep)
    assert got == ref_window(frames, 5, direction)


@pytest.mark.parametrize("direction", ["x", "y"])
def test_minimum_max_size(direction):
    # max_width = max_height = 1: 1 x 1 frames only (a depth-1 line buffer).
    frames = random_frames([(1, 1)] * 3, seed=3)
    for stall in STALLS:
        got = rtl_window(frames, 3, direction, stall=stall, max_width=1, max_height=1)
        assert got == ref_window(frames, 3, direction)


def transfer_cycles(dut, frames, direction, stall=(0.0, 0.0)):
    """Cycles of each transfer on i and o, and of each cycle i was valid but not ready."""
    rec = {}
    geo = {} if direction == "x" else {"width": dut.width, "height": dut.height}
    payloads, sideband = frames_to_payloads(frames, **geo)
    out = run_stream(dut, payloads, len(payloads), *stall, extra_setup=record_transfers(rec),
                     sideband=sideband)
    assert out == ref_window(frames, dut.taps, direction)
    return rec


def assert_frames_paced(outs, sizes, row_clocks=lambda w: w):
    """Within each frame the outputs come one per clock, a row every ``row_clocks(width)``
    clocks (``width``: rows back to back), without other pauses."""
    start = 0
    for w, h in sizes:
        frame = outs[start:start + w * h]
        assert frame == [frame[0] + y * row_clocks(w) + x for y in range(h) for x in range(w)]
        start += w * h


@pytest.mark.parametrize("taps", [1, 3, 5])
def test_horizontal_timing(taps):
    r = taps // 2
    frames = random_frames([(7, 5), (9, 4)])
    dut = HorizontalWindow(unsigned(8), taps, 16)
    rec = transfer_cycles(dut, frames, "x")
    n = len(rec["i"])
    # Full rate, rows and frames back to back: the output never pauses.
    assert rec["i"] == list(range(rec["i"][0], rec["i"][0] + n))
    assert rec["o"] == list(range(rec["o"][0], rec["o"][0] + n))
    assert rec["o"][0] - rec["i"][r] == dut.latency == 2
    assert rec["o"][-1] - rec["i"][-1] == r + 2          # self-flush of the last r pixels
    assert rec["blocked"] == []
    # Input gaps never cause the block to stall its source.
    rec = transfer_cycles(HorizontalWindow(unsigned(8), taps, 16), frames, "x", (0.4, 0.0))
    assert rec["blocked"] == []


@pytest.mark.parametrize("read_latency", [2, 1])
@pytest.mark.parametrize("taps", [1, 3, 5])
def test_vertical_timing(taps, read_latency):
    r = taps // 2
    sizes = [(7, 5), (9, 4)]
    frames = random_frames(sizes)
    dut = VerticalWindow(unsigned(8), taps, 16, 12, read_latency=read_latency)
    rec = transfer_cycles(dut, frames, "y")
    # Rows back to back: within a frame the output never pauses, and the source is
    # held only during the flush of r rows, once per frame.
    assert_frames_paced(rec["o"], sizes)
    assert len(rec["blocked"]) <= r * sizes[0][0] + 1
    assert rec["o"][0] - rec["i"][r * sizes[0][0]] == dut.latency == \
        (2 + read_latency if taps > 1 else 2)
    w = sizes[-1][0]
    assert rec["o"][-1] - rec["i"][-1] == r * w + dut.latency


# Frames 1 and 2 pixels wide (they run over 3 internal columns in VerticalWindow) and
# 1 or 2 rows high, back to back in all orders with wider ones.
NARROW = [(1, 1), (2, 1), (1, 2), (2, 2), (1, 7), (2, 5), (5, 1), (1, 12), (2, 12), (5, 2),
          (1, 3), (16, 2), (1, 1), (2, 1), (2, 9), (1, 1)]
STALLS_MORE = [(0.0, 0.0), (0.3, 0.3), (0.6, 0.1), (0.1, 0.6)]


@pytest.mark.parametrize("direction", ["x", "y"])
@pytest.mark.parametrize("taps", [1, 3, 5, 11])
@pytest.mark.parametrize("stall", STALLS_MORE)
def test_narrow_and_short_frames(direction, taps, stall):
    frames = random_frames(NARROW, seed=taps + 40)
    got = rtl_window(frames, taps, direction, stall=stall, seed=taps)
    assert got == ref_window(frames, taps, direction)
    assert [np.shape(f) for f in payloads_to_frames(got)] == [(h, w, taps) for w, h in NARROW]


@pytest.mark.parametrize("taps", [3, 11, 15])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_vertical_random_sizes(taps, seed):
    rng = np.random.default_rng(100 + seed)
    sizes = [(int(rng.integers(1, 5)), int(rng.integers(1, 13))) for _ in range(10)]
    stall = (float(rng.uniform(0, 0.7)), float(rng.uniform(0, 0.7)))
    frames = random_frames(sizes, seed=seed)
    got = rtl_window(frames, taps, "y", stall=stall, seed=seed)
    assert got == ref_window(frames, taps, "y")


@pytest.mark.parametrize("taps", [3, 5, 11])
def test_vertical_narrow_timing(taps):
    """Widths 1 and 2: a row every 3 clocks (the pad columns up to column 2), its pixels
    one per clock; behind a source at full rate, a pixel of a 2-pixel-wide frame waits
    1 clock in the skid buffer (the pad column), on top of the latency."""
    r = taps // 2
    sizes = [(2, taps + 1), (1, taps + 1), (2, 2)]
    frames = random_frames(sizes)
    dut = VerticalWindow(unsigned(8), taps, 16, 12)
    rec = transfer_cycles(dut, frames, "y")
    assert_frames_paced(rec["o"], sizes, row_clocks=lambda w: max(w, 3))
    assert rec["o"][0] - rec["i"][r * 2] == dut.latency + 1 == 5
    assert rec["o"][-1] - rec["i"][-1] == r * 3 + dut.latency + 1


def register_bits(dut):
    """Flip-flops of the elaborated design (not counting memory read registers)."""
    text = rtlil.convert(dut)
    return sum(int(w) for w in re.findall(r"cell \$dff \S+\n    parameter \\WIDTH (\d+)", text))


@pytest.mark.parametrize("taps", [1, 3, 5, 11, 15])
def test_vertical_pixel_registers(taps):
    """Pixel-wide registers: the output (taps pixels), the newest row's pixel twice and
    the line buffer's second read register (taps - 1 pixels; taps > 1), and the input
    skid buffer (2); no pipeline skew (that was taps * (taps - 1) / 2).  With one read
    register: the newest row's pixel once, and no second read register."""
    narrow = register_bits(VerticalWindow(unsigned(8), taps, 16, 12))
    wide = register_bits(VerticalWindow(unsigned(16), taps, 16, 12))
    assert wide - narrow == 8 * (taps + (2 + (taps - 1) + 2 if taps > 1 else 2))
    narrow = register_bits(VerticalWindow(unsigned(8), taps, 16, 12, read_latency=1))
    wide = register_bits(VerticalWindow(unsigned(16), taps, 16, 12, read_latency=1))
    assert wide - narrow == 8 * (taps + (1 + 2 if taps > 1 else 2))


# One read register (the Virtex builds): the same windows under every stall pattern, the
# frames of CASES, narrow and short frames, and random sizes.
@pytest.mark.parametrize("taps, sizes", CASES)
@pytest.mark.parametrize("stall", STALLS)
def test_vertical_one_read_register(taps, sizes, stall):
    frames = random_frames(sizes, seed=taps + 7)
    got = rtl_window(frames, taps, "y", stall=stall, seed=taps + 1, read_latency=1)
    assert got == ref_window(frames, taps, "y")


@pytest.mark.parametrize("taps", [3, 5, 11])
@pytest.mark.parametrize("stall", STALLS_MORE)
def test_vertical_one_read_register_narrow(taps, stall):
    frames = random_frames(NARROW, seed=taps + 50)
    got = rtl_window(frames, taps, "y", stall=stall, seed=taps, read_latency=1)
    assert got == ref_window(frames, taps, "y")


@pytest.mark.parametrize("lockstep", [False, True])
@pytest.mark.parametrize("taps", [3, 15])
@pytest.mark.parametrize("seed", [0, 1])
def test_vertical_one_read_register_random_sizes(taps, seed, lockstep):
    rng = np.random.default_rng(200 + seed)
    sizes = [(int(rng.integers(1, 6)), int(rng.integers(1, 13))) for _ in range(10)]
    stall = (float(rng.uniform(0, 0.7)), float(rng.uniform(0, 0.7)))
    frames = random_frames(sizes, seed=seed)
    got = rtl_window(frames, taps, "y", stall=stall, seed=seed, lockstep=lockstep,
                     read_latency=1)
    assert got == ref_window(frames, taps, "y")


def test_read_latency_context():
    assert default_read_latency() == 2
    assert VerticalWindow(unsigned(8), 5, 16, 12).read_latency == 2
    outer = FIR1D((1, 2, 1), unsigned(8), 2, 9, "y", 16, 12)
    with vertical_window_read_latency(1):
        assert default_read_latency() == 1
        assert VerticalWindow(unsigned(8), 5, 16, 12).read_latency == 1
        assert VerticalWindow(unsigned(8), 5, 16, 12, read_latency=2).read_latency == 2
        inner = FIR1D((1, 2, 1), unsigned(8), 2, 9, "y", 16, 12)
    assert default_read_latency() == 2
    assert inner.latency == outer.latency - 1
    with pytest.raises(ValueError, match="^read_latency must be 1 or 2, not 3$"):
        VerticalWindow(unsigned(8), 5, 16, 12, read_latency=3)
    with pytest.raises(ValueError, match="^read_latency must be 1 or 2, not True$"):
        with vertical_window_read_latency(True):
            pass


@pytest.mark.parametrize("direction", ["x", "y"])
def test_ready_registered(direction):
    dut = make_dut(direction, unsigned(8), 5)
    setup = () if direction == "x" else ((dut.width, 4), (dut.height, 3))
    assert ready_is_registered(dut, {"data": 1, "sof": 0, "eol": 0}, setup=setup)


def test_ports():
    h = HorizontalWindow(signed(9), 5, 640)
    assert h.i.payload.shape().size == 11
    assert h.o.payload.data.shape() == data.ArrayLayout(signed(9), 5)
    v = VerticalWindow(RGB, 3, 640, 480)
    assert v.o.payload.data.shape() == data.ArrayLayout(RGB, 3)
    assert len(v.width) == 10 and len(v.height) == 9
    assert (v.taps, v.max_width, v.max_height) == (3, 640, 480)


@pytest.mark.parametrize("cls, extra", [(HorizontalWindow, ()), (VerticalWindow, (8,))])
def test_errors(cls, extra):
    with pytest.raises(ValueError,
                       match=r"^Number of taps must be odd and between 1 and 63, not 4$"):
        cls(unsigned(8), 4, 16, *extra)
    with pytest.raises(ValueError,
                       match=r"^Number of taps must be odd and between 1 and 63, not 0$"):
        cls(unsigned(8), 0, 16, *extra)
    with pytest.raises(ValueError,
                       match=r"^Number of taps must be odd and between 1 and 63, not 65$"):
        cls(unsigned(8), 65, 16, *extra)
    with pytest.raises(TypeError, match=r"^Number of taps must be an integer, not '3'$"):
        cls(unsigned(8), "3", 16, *extra)
    with pytest.raises(TypeError,
                       match=r"^Pixel data shape must be a shape-like object, not 'u8'$"):
        cls("u8", 3, 16, *extra)
    with pytest.raises(ValueError, match=r"^max_width must be between 1 and 4096, not 0$"):
        cls(unsigned(8), 3, 0, *extra)
    with pytest.raises(ValueError, match=r"^max_width must be between 1 and 4096, not 4097$"):
        cls(unsigned(8), 3, 4097, *extra)
    with pytest.raises(TypeError, match=r"^lockstep must be a bool, not 1$"):
        cls(unsigned(8), 3, 16, *extra, lockstep=1)


def test_vertical_height_errors():
    with pytest.raises(ValueError, match=r"^max_height must be between 1 and 4096, not 0$"):
        VerticalWindow(unsigned(8), 3, 16, 0)
    with pytest.raises(TypeError, match=r"^max_height must be an integer, not None$"):
        VerticalWindow(unsigned(8), 3, 16, None)
