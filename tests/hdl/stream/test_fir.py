# amaranth: UnusedElaboratable=no
"""FIR1D against a numpy reference built on ridgeflow.golden.fixedpoint."""

import numpy as np
import pytest
from amaranth.back import rtlil
from amaranth.hdl import signed, unsigned
from amaranth.lib import data

from ridgeflow.golden.fixedpoint import round_shift, saturate
from ridgeflow.hdl.stream.fir import FIR1D
from ridgeflow.sim.harness.pysim_stream import (frames_to_payloads, payloads_to_frames, record_transfers,
                              run_stream)

STALLS = [(0.0, 0.0), (0.3, 0.3)]
DERIV = data.StructLayout({"x": signed(8), "y": signed(8), "t": signed(8)})
TENSOR = data.ArrayLayout(signed(10), 6)


def ref_fir_frame(frame, coeffs, shift, out_bits, direction, sat=True):
    """One channel: edge-replicated correlation, round half up, saturate."""
    a = np.asarray(frame, dtype=np.int64)
    k = len(coeffs)
    r = k // 2
    if direction == "x":
        p = np.pad(a, ((0, 0), (r, r)), mode="edge")
        acc = sum(int(c) * p[:, i:i + a.shape[1]] for i, c in enumerate(coeffs))
    else:
        p = np.pad(a, ((r, r), (0, 0)), mode="edge")
        acc = sum(int(c) * p[i:i + a.shape[0], :] for i, c in enumerate(coeffs))
    out = round_shift(np.asarray(acc, dtype=np.int64), shift)
    return saturate(out, out_bits) if sat else out


def ref_fir(frames, coeffs, shift, out_bits, direction, keys=None, sat=True):
    """Pixel payloads of the filtered frames; ``keys`` lists the channels of struct data."""
    out = []
    for frame in frames:
        if keys is None:
            res = ref_fir_frame(frame, coeffs, shift, out_bits, direction, sat)
            get = lambda y, x: int(res[y, x])
        else:
            res = {k: ref_fir_frame([[px[k] for px in row] for row in frame], coeffs, shift,
                                    out_bits, direction, sat) for k in keys}
            if isinstance(keys, range):
                get = lambda y, x: [int(res[k][y, x]) for k in keys]
            else:
                get = lambda y, x: {k: int(res[k][y, x]) for k in keys}
        h, w = len(frame), len(frame[0])
        for y in range(h):
            for x in range(w):
                out.append({"data": get(y, x), "sof": int(x == 0 and y == 0),
                            "eol": int(x == w - 1)})
    return out


def rtl_fir(frames, coeffs, in_shape, shift, out_bits, direction, stall=(0.0, 0.0), seed=0,
            saturate=True):
    dut = FIR1D(coeffs, in_shape, shift, out_bits, direction, max_width=16, max_height=12,
                saturate=saturate)
    payloads, sideband = frames_to_payloads(frames, width=dut.width, height=dut.height)
    return run_stream(dut, payloads, len(payloads), *stall, seed=seed, sideband=sideband)


def random_frames(sizes, lo, hi, seed, keys=None):
    rng = np.random.default_rng(seed)
    frames = []
    for w, h in sizes:
        if keys is None:
            frames.append(rng.integers(lo, hi, (h, w)).tolist())
        elif isinstance(keys, range):
            frames.append([[[int(v) for v in rng.integers(lo, hi, len(keys))]
                            for _ in range(w)] for _ in range(h)])
        else:
            frames.append([[{k: int(rng.integers(lo, hi)) for k in keys}
                            for _ in range(w)] for _ in range(h)])
    return frames


# coeffs, in_shape, shift, out_bits, value range, frame sizes
CASES = [
    ([1, 2, 1], unsigned(8), 2, 9, (0, 256), [(7, 5), (9, 4)]),
    ([1, 4, 6, 4, 1], unsigned(8), 4, 9, (0, 256), [(1, 1), (3, 2), (7, 5)]),
    ([-1, 0, 1], unsigned(8), 0, 9, (0, 256), [(5, 3), (1, 4)]),
    ([-1, 8, 0, -8, 1], signed(8), 3, 8, (-128, 128), [(7, 5), (2, 6)]),   # saturates
    ([1, -3, 1], signed(8), 1, 8, (-128, 128), [(6, 4)]),                  # negative halves
    ([3], signed(6), 1, 5, (-32, 32), [(4, 3)]),                           # one tap
    ([1, 6, 15, 20, 15, 6, 1], unsigned(8), 6, 8, (0, 256), [(16, 12)]),   # 7 taps, 255 -> 127
    ([3, 3, 4, 3, 3], signed(9), 2, 11, (-256, 256), [(8, 5)]),            # paper spatial
    ([5, 6, 5], signed(14), 3, 15, (-8192, 8192), [(7, 4)]),               # paper tensor
    ([1, 2, 2, 4, 4, 4, 4, 4, 2, 2, 1], signed(18), 5, 18, (-1 << 17, 1 << 17),
     [(13, 12), (3, 2)]),                                                  # improved tensor
    ([-7, 0, 5, 16, -1, 73, -6], unsigned(8), 2, 12, (0, 256), [(9, 6)]),  # mixed constants
    ([-7, 0, 5, 16, -1, 73, -6], signed(6), 0, 10, (-32, 32), [(9, 6)]),
]


@pytest.mark.parametrize("direction", ["x", "y"])
@pytest.mark.parametrize("coeffs, in_shape, shift, out_bits, vrange, sizes", CASES)
@pytest.mark.parametrize("stall", STALLS)
def test_fir(direction, coeffs, in_shape, shift, out_bits, vrange, sizes, stall):
    frames = random_frames(sizes, *vrange, seed=len(coeffs) + shift)
    got = rtl_fir(frames, coeffs, in_shape, shift, out_bits, direction, stall, seed=3)
    assert got == ref_fir(frames, coeffs, shift, out_bits, direction)
    assert [np.shape(f) for f in payloads_to_frames(got)] == [(h, w) for w, h in sizes]


@pytest.mark.parametrize("direction", ["x", "y"])
@pytest.mark.parametrize("stall", STALLS)
def test_saturation_fires(direction, stall):
    # Extreme values: the derivative filter clips both ways, the result stays exact otherwise.
    frames = [[[127, -128, 127, -128, 127], [-128, 127, -128, 127, -128],
               [127, 127, -128, -128, 0], [0, 1, -1, 2, -2]]]
    coeffs = [-1, 8, 0, -8, 1]
    unclipped = ref_fir_frame(frames[0], coeffs, 3, 8, direction, sat=False)
    assert unclipped.max() > 127 and unclipped.min() < -128
    got = rtl_fir(frames, coeffs, signed(8), 3, 8, direction, stall, seed=5)
    assert got == ref_fir(frames, coeffs, 3, 8, direction)


@pytest.mark.parametrize("direction", ["x", "y"])
@pytest.mark.parametrize("stall", STALLS)
def test_three_channels(direction, stall):
    keys = list(DERIV.members)
    frames = random_frames([(7, 5), (9, 4)], -128, 128, seed=11, keys=keys)
    got = rtl_fir(frames, [1, 2, 1], DERIV, 2, 8, direction, stall, seed=7)
    assert got == ref_fir(frames, [1, 2, 1], 2, 8, direction, keys=keys)


@pytest.mark.parametrize("direction", ["x", "y"])
@pytest.mark.parametrize("stall", STALLS)
def test_six_channels(direction, stall):
    keys = range(6)
    frames = random_frames([(5, 4), (3, 3)], -512, 512, seed=12, keys=keys)
    got = rtl_fir(frames, [1, 4, 6, 4, 1], TENSOR, 4, 10, direction, stall, seed=8)
    assert got == ref_fir(frames, [1, 4, 6, 4, 1], 4, 10, direction, keys=keys)


@pytest.mark.parametrize("direction", ["x", "y"])
@pytest.mark.parametrize("stall", STALLS)
def test_no_saturation(direction, stall):
    # saturate=False is allowed when the range provably fits: [-255, 255] in signed(9).
    frames = random_frames([(6, 5)], 0, 256, seed=13)
    got = rtl_fir(frames, [-1, 0, 1], unsigned(8), 0, 9, direction, stall, seed=9,
                  saturate=False)
    assert got == ref_fir(frames, [-1, 0, 1], 0, 9, direction, sat=False)


FLOW = data.StructLayout({"u": signed(10), "v": signed(10), "valid": 1})


@pytest.mark.parametrize("direction", ["x", "y"])
@pytest.mark.parametrize("stall", STALLS)
def test_centre_field_travels_with_the_sums(direction, stall):
    """The velocity passes: u, v filtered, ``valid`` passed on from the centre tap."""
    coeffs = [2, 2, 2, 4, 4, 4, 4, 4, 2, 2, 2]
    rng = np.random.default_rng(5)
    frames = [[[{"u": int(rng.integers(-512, 512)), "v": int(rng.integers(-512, 512)),
                 "valid": int(rng.integers(0, 2))} for _ in range(w)] for _ in range(h)]
              for w, h in ((13, 12), (3, 2), (1, 3))]
    dut = FIR1D(coeffs, FLOW, 5, 11, direction, max_width=16, max_height=12,
                saturate=False, centre=("valid",))
    assert dut.out_shape == data.StructLayout({"u": signed(11), "v": signed(11), "valid": 1})
    assert dut.centre == ("valid",)
    payloads, sideband = frames_to_payloads(frames, width=dut.width, height=dut.height)
    got = run_stream(dut, payloads, len(payloads), *stall, seed=4, sideband=sideband)
    want = ref_fir(frames, coeffs, 5, 11, direction, keys=("u", "v"))
    i = 0
    for frame in frames:
        for row in frame:
            for px in row:
                want[i]["data"]["valid"] = px["valid"]
                i += 1
    assert got == want


def test_ranges_and_ports():
    fir = FIR1D([-1, 0, 1], unsigned(8), 0, 9, "x")
    assert not fir.can_saturate
    assert [(r.lo, r.hi) for r in fir.out_ranges] == [(-255, 255)]
    fir = FIR1D([1, 4, 6, 4, 1], unsigned(8), 4, 8, "y", max_width=640, max_height=480)
    assert fir.can_saturate                       # 255 rounds to 255 > 127
    assert fir.sum_levels == 3                    # 5 products + rounding constant
    assert not fir.shift_only                     # 6 is not a power of two
    assert fir.latency == 4 + 2 + 3 == 9 and fir.taps == 5
    assert fir.o.payload.data.shape() == signed(8)
    assert len(fir.width) == 10 and len(fir.height) == 9
    fir = FIR1D([1, 2, 1], DERIV, 2, 9, "x")
    assert fir.out_shape == data.StructLayout({"x": signed(9), "y": signed(9), "t": signed(9)})
    assert fir.shift_only                         # no product registers
    assert fir.sum_levels == 2 and fir.latency == 2 + 1 + 2 == 5
    assert FIR1D([0, 4, 0], DERIV, 0, 9, "x").sum_levels == 1
    assert FIR1D([1] * 11, DERIV, 5, 9, "y", 64, 48).latency == 4 + 1 + 4 == 9
    assert FIR1D([1] * 11, DERIV, 5, 9, "x", 64, 48).latency == 2 + 1 + 4 == 7
    assert FIR1D([-1, 0, 1], DERIV, 0, 9, "y", 64, 48).latency == 4 + 2 + 1 == 7
    assert FIR1D([3], DERIV, 1, 9, "y", 64, 48).latency == 2 + 2 + 1 == 5
    assert FIR1D([4], DERIV, 0, 11, "y", 64, 48).latency == 2 + 1 + 1 == 4
    assert [FIR1D(c, DERIV, 0, 16).shift_only for c in
            ([1, 2, 4, 4, 4, 2, 1], [0, 4, 0], [0, 0, 0], [1, -2, 1], [1, 3, 1], [2, 8, 16])] \
        == [True, True, True, False, False, True]
    fir = FIR1D([1, 2, 1], TENSOR, 2, 12, "y", 64, 48)
    assert fir.out_shape == data.ArrayLayout(signed(12), 6)


def test_errors():
    u8 = unsigned(8)
    with pytest.raises(ValueError, match=r"^Number of filter coefficients must be odd and "
                                         r"between 1 and 63, not 4$"):
        FIR1D([1, 1, 1, 1], u8, 0, 9)
    with pytest.raises(ValueError, match=r"^Number of filter coefficients must be odd and "
                                         r"between 1 and 63, not 0$"):
        FIR1D([], u8, 0, 9)
    with pytest.raises(TypeError, match=r"^Filter coefficients must be a sequence of integers, "
                                        r"not \[1, 0.5, 1\]$"):
        FIR1D([1, 0.5, 1], u8, 0, 9)
    with pytest.raises(TypeError, match=r"^Input shape must be an integer shape, or a struct or "
                                        r"array layout of integer shapes, not 'u8'$"):
        FIR1D([1], "u8", 0, 9)
    nested = data.StructLayout({"a": DERIV})
    with pytest.raises(TypeError, match=r"^Input shape must be an integer shape"):
        FIR1D([1], nested, 0, 9)
    with pytest.raises(ValueError, match=r"^Shift must be a non-negative integer, not -1$"):
        FIR1D([1], u8, -1, 9)
    with pytest.raises(ValueError, match=r"^Output width must be an integer between 1 and 64, "
                                         r"not 0$"):
        FIR1D([1], u8, 0, 0)
    with pytest.raises(ValueError, match=r"^Direction must be 'x' or 'y', not 'z'$"):
        FIR1D([1], u8, 0, 9, "z")
    with pytest.raises(TypeError, match=r"^max_width is required for direction 'y'$"):
        FIR1D([1], u8, 0, 9, "y")
    with pytest.raises(TypeError, match=r"^max_height is required for direction 'y'$"):
        FIR1D([1], u8, 0, 9, "y", max_width=16)
    with pytest.raises(ValueError, match=r"^max_width must be between 1 and 4096, not 0$"):
        FIR1D([1], u8, 0, 9, "x", max_width=0)
    with pytest.raises(TypeError, match=r"^saturate must be a bool, not 1$"):
        FIR1D([1], u8, 0, 9, saturate=1)
    with pytest.raises(ValueError, match=r"^Output range \[0, 255\] does not fit in signed\(8\); "
                                         r"use saturate=True or a wider output$"):
        FIR1D([1, 2, 1], u8, 2, 8, saturate=False)
    with pytest.raises(TypeError, match=r"^centre fields need a struct layout input shape, "
                                        r"not unsigned\(8\)$"):
        FIR1D([1], u8, 0, 9, centre=("valid",))
    with pytest.raises(ValueError, match=r"^centre field 'ok' is not a field of the input "
                                         r"\(fields: u, v, valid\)$"):
        FIR1D([1], FLOW, 0, 11, centre=("valid", "ok"))
    with pytest.raises(ValueError, match=r"^every field is a centre field: nothing to filter$"):
        FIR1D([1], FLOW, 0, 11, centre=("u", "v", "valid"))


@pytest.mark.parametrize("in_shape", [unsigned(8), signed(6)])
@pytest.mark.parametrize("direction", ["x", "y"])
def test_constant_taps_at_the_extremes(in_shape, direction):
    """Shift-and-add products of negative, zero, power-of-two and odd taps, on the
    extreme input values (where a sign extension or a carry would go wrong)."""
    coeffs = [-7, 0, 5, 16, -1, 73, -6]
    lo = -(1 << (in_shape.width - 1)) if in_shape.signed else 0
    hi = (1 << (in_shape.width - 1)) - 1 if in_shape.signed else (1 << in_shape.width) - 1
    rng = np.random.default_rng(21)
    frames = [rng.choice([lo, lo + 1, -1 if in_shape.signed else 1, 0, hi - 1, hi],
                         (6, 9)).tolist() for _ in range(2)]
    for shift, out_bits in ((0, 16), (3, 8)):
        got = rtl_fir(frames, coeffs, in_shape, shift, out_bits, direction, seed=2)
        assert got == ref_fir(frames, coeffs, shift, out_bits, direction)


def test_no_multiplier_cells():
    """The constant taps are shifts and adds: no $mul cell for Yosys to map to a DSP."""
    fir = FIR1D([-7, 0, 5, 16, -1, 73, -6], TENSOR, 3, 16, "y", max_width=16, max_height=8)
    text = rtlil.convert(fir)
    assert "cell $mul " not in text
    # -7 = 1 - 8 and -6 = 2 - 8: a subtraction each, -1 a negation, per channel.
    assert text.count("cell $sub ") >= 6 * 2 and text.count("cell $neg ") >= 6


# coeffs, shift, out_bits: shift-only masks (no product registers) and others.
LATENCY_CASES = [
    ([1, 2, 1], 2, 9),
    ([1, 4, 6, 4, 1], 4, 9),
    ([3], 1, 9),
    ([4], 0, 11),
    ([-1, 0, 1], 0, 9),
    ([0, 0, 0], 0, 4),
    ([1, 2, 4, 4, 4, 2, 1], 4, 10),
    ([1, 2, 2, 4, 4, 4, 4, 4, 2, 2, 1], 5, 9),
]


@pytest.mark.parametrize("direction", ["x", "y"])
@pytest.mark.parametrize("coeffs, shift, out_bits", LATENCY_CASES)
def test_latency_measured(direction, coeffs, shift, out_bits):
    """At full rate, output pixel (0, 0) goes out ``latency`` clocks after the input pixel
    that completes its window, and the output never pauses within a frame; the values
    match the reference, also under gaps and back-pressure."""
    sizes = [(8, 7), (5, 6)]
    frames = random_frames(sizes, 0, 256, seed=len(coeffs))
    r = len(coeffs) // 2
    dut = FIR1D(coeffs, unsigned(8), shift, out_bits, direction, max_width=16, max_height=12)
    rec = {}
    payloads, sideband = frames_to_payloads(frames, width=dut.width, height=dut.height)
    got = run_stream(dut, payloads, len(payloads), extra_setup=record_transfers(rec),
                     sideband=sideband)
    ref = ref_fir(frames, coeffs, shift, out_bits, direction)
    assert got == ref
    completes = r if direction == "x" else r * sizes[0][0]
    assert rec["o"][0] - rec["i"][completes] == dut.latency
    n = sizes[0][0] * sizes[0][1]
    assert rec["o"][:n] == list(range(rec["o"][0], rec["o"][0] + n))
    for stall in [(0.3, 0.3), (0.6, 0.6)]:
        assert rtl_fir(frames, coeffs, unsigned(8), shift, out_bits, direction, stall,
                       seed=4) == ref


def test_shift_only_has_no_product_registers():
    """The products of a power-of-two mask are wires: no prod register in the design."""
    text = rtlil.convert(FIR1D([1, 2, 4, 4, 4, 2, 1], TENSOR, 4, 14, "x"))
    assert "prod_0_0" in text and "cell $dff" in text
    assert all("prod" not in line for line in text.splitlines()
               if line.lstrip().startswith("connect \\Q"))
    text = rtlil.convert(FIR1D([1, 3, 1], TENSOR, 2, 14, "x"))
    assert any("prod" in line for line in text.splitlines()
               if line.lstrip().startswith("connect \\Q"))
