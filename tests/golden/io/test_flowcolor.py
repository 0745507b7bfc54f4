"""Tests for ridgeflow.golden.io.flowcolor (Middlebury colour coding)."""

import math

import numpy as np
import pytest

from ridgeflow.golden.io.flowcolor import COLOUR_WHEEL, colour_wheel_legend, flow_to_rgb


def _reference_wheel():
    """makecolorwheel() from the Middlebury colorcode.cpp, line by line."""
    RY, YG, GC, CB, BM, MR = 15, 6, 4, 11, 13, 6
    wheel = []
    for i in range(RY):
        wheel.append((255, 255 * i // RY, 0))
    for i in range(YG):
        wheel.append((255 - 255 * i // YG, 255, 0))
    for i in range(GC):
        wheel.append((0, 255, 255 * i // GC))
    for i in range(CB):
        wheel.append((0, 255 - 255 * i // CB, 255))
    for i in range(BM):
        wheel.append((255 * i // BM, 0, 255))
    for i in range(MR):
        wheel.append((255, 0, 255 - 255 * i // MR))
    return wheel


def _reference_colour(fx, fy):
    """computeColor() from colorcode.cpp (scalar, in double), returned as RGB."""
    wheel = _reference_wheel()
    ncols = len(wheel)
    rad = math.sqrt(fx * fx + fy * fy)
    a = math.atan2(-fy, -fx) / math.pi
    fk = (a + 1.0) / 2.0 * (ncols - 1)
    k0 = int(fk)
    k1 = (k0 + 1) % ncols
    f = fk - k0
    pix = []
    for b in range(3):
        col0 = wheel[k0][b] / 255.0
        col1 = wheel[k1][b] / 255.0
        col = (1 - f) * col0 + f * col1
        if rad <= 1:
            col = 1 - rad * (1 - col)
        else:
            col *= .75
        pix.append(int(255.0 * col))
    return tuple(pix)


def _one(u, v, max_flow=1.0):
    return tuple(int(c) for c in flow_to_rgb(np.array([[[u, v]]]), max_flow=max_flow)[0, 0])


def test_wheel_matches_reference():
    assert len(COLOUR_WHEEL) == 55
    assert [tuple(c) for c in COLOUR_WHEEL.tolist()] == _reference_wheel()


@pytest.mark.parametrize("u, v, expected", [
    (1.0, 0.0, (255, 0, 0)),        # right: red (wheel colour 0)
    (-1.0, 0.0, (0, 209, 255)),     # left: wheel colour 27, light blue
    (0.0, 1.0, (255, 229, 0)),      # down: between colours 13 and 14, yellow
    (0.0, -1.0, (88, 0, 255)),      # up: between colours 40 and 41, violet
    (0.5, 0.0, (255, 127, 127)),    # half magnitude: half saturated
    (2.0, 0.0, (191, 0, 0)),        # beyond max_flow: darkened by 0.75
])
def test_known_directions(u, v, expected):
    got = _one(u, v)
    assert got == _reference_colour(u, v)
    assert all(abs(g - e) <= 1 for g, e in zip(got, expected)), (got, expected)


def test_matches_reference_on_a_grid():
    rng = np.random.default_rng(7)
    flow = rng.uniform(-1.3, 1.3, size=(12, 17, 2))
    flow[0, 0] = (0.0, 0.0)
    flow[0, 1] = (-1.0, -0.0)
    flow[0, 2] = (-1.0, 0.0)
    rgb = flow_to_rgb(flow, max_flow=1.0)
    for y in range(flow.shape[0]):
        for x in range(flow.shape[1]):
            assert tuple(rgb[y, x].tolist()) == _reference_colour(*flow[y, x]), (y, x)


def test_zero_flow_is_white_and_unknown_is_black():
    flow = np.zeros((3, 4, 2), np.float32)
    flow[1, 1] = (1e10, 0.0)
    flow[2, 3] = (np.nan, 0.0)
    flow[0, 3] = (0.0, -np.inf)
    rgb = flow_to_rgb(flow)
    assert rgb.shape == (3, 4, 3) and rgb.dtype == np.uint8
    black = np.zeros((3, 4), bool)
    black[1, 1] = black[2, 3] = black[0, 3] = True
    assert np.all(rgb[black] == 0)
    assert np.all(rgb[~black] == 255)


def test_default_max_flow_ignores_unknown():
    flow = np.array([[[3.0, 4.0], [1.5, 2.0], [1e10, 1e10]]])
    rgb = flow_to_rgb(flow)
    assert tuple(rgb[0, 0].tolist()) == _reference_colour(0.6, 0.8)   # |flow| = max: saturated
    assert tuple(rgb[0, 1].tolist()) == _reference_colour(0.3, 0.4)   # half
    assert tuple(rgb[0, 2].tolist()) == (0, 0, 0)
    np.testing.assert_array_equal(flow_to_rgb(flow), flow_to_rgb(flow, max_flow=5.0))
    np.testing.assert_array_equal(flow_to_rgb(2 * flow[:, :2]), flow_to_rgb(flow[:, :2]))


def test_bad_arguments():
    with pytest.raises(ValueError, match=r"\(H, W, 2\)"):
        flow_to_rgb(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="max_flow"):
        flow_to_rgb(np.zeros((2, 2, 2)), max_flow=0)
    with pytest.raises(ValueError, match="size"):
        colour_wheel_legend(0)


def test_legend():
    leg = colour_wheel_legend(64)
    assert leg.shape == (64, 64, 3) and leg.dtype == np.uint8
    assert tuple(leg[0, 0].tolist()) == (255, 255, 255)                  # outside the disc
    assert tuple(colour_wheel_legend(8, background=(0, 0, 0))[0, 0].tolist()) == (0, 0, 0)
    assert np.all(leg[31:33, 31:33].astype(int) >= 240)                  # centre: near white
    right, bottom = leg[32, 63].astype(int), leg[63, 32].astype(int)
    assert right[0] > 240 and right[1] < 20 and right[2] < 20           # right: red
    assert bottom[0] > 240 and bottom[1] > 200 and bottom[2] < 20       # down: yellow
    fx = (63 + 0.5 - 32) / 32
    fy = (32 + 0.5 - 32) / 32
    assert tuple(leg[32, 63].tolist()) == _reference_colour(fx, fy)
    assert colour_wheel_legend(1).shape == (1, 1, 3)
