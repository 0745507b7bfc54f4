# amaranth: UnusedElaboratable=no
import numpy as np
import pytest
from amaranth.hdl import signed, unsigned
from amaranth.lib import data
from amaranth.sim import Simulator

from hdl.line_buffer import LineBuffer


def ref_line_buffer(values, width):
    """r_data after each enabled clock: the value one row (``width`` writes) earlier."""
    return [values[k - width] if k >= width else None for k in range(len(values))]


def rtl_line_buffer(shape, max_width, width, values, stall, seed):
    """Write ``values`` row by row (``addr`` = column); r_data after each enabled clock."""
    dut = LineBuffer(shape, max_width)
    rng = np.random.default_rng(seed)
    out = []

    async def bench(ctx):
        k = 0
        held = None
        while k < len(values):
            en = not (stall and rng.random() < stall)
            ctx.set(dut.en, en)
            ctx.set(dut.addr, k % width)
            ctx.set(dut.w_data, values[k])
            await ctx.tick()
            now = ctx.get(dut.r_data)
            if en:
                out.append(now)
                held = now
                k += 1
            elif held is not None:
                assert now == held           # r_data holds while en is low

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    return out


CASES = [
    # shape, max_width, width
    (unsigned(8), 1, 1),
    (unsigned(8), 16, 1),
    (unsigned(8), 16, 2),
    (signed(8), 16, 7),
    (signed(8), 16, 16),
    (unsigned(3), 5, 5),
]


@pytest.mark.parametrize("shape, max_width, width", CASES)
@pytest.mark.parametrize("stall", [0.0, 0.3])
def test_row_delay(shape, max_width, width, stall):
    rng = np.random.default_rng(width)
    lo, hi = (-128, 128) if shape.signed else (0, 1 << shape.width)
    values = [int(v) for v in rng.integers(lo, hi, width * 6)]
    got = rtl_line_buffer(shape, max_width, width, values, stall, 1)
    ref = ref_line_buffer(values, width)
    assert got[width:] == ref[width:]


def test_struct_words():
    layout = data.StructLayout({"a": signed(8), "b": signed(8)})
    values = [{"a": k - 10, "b": 3 * k - 40} for k in range(24)]
    dut = LineBuffer(layout, 8)
    got = []

    async def bench(ctx):
        for k, v in enumerate(values):
            ctx.set(dut.en, 1)
            ctx.set(dut.addr, k % 6)
            ctx.set(dut.w_data, v)
            await ctx.tick()
            c = ctx.get(dut.r_data)
            got.append({"a": c.a, "b": c.b})

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    assert got[6:] == values[:-6]


def test_errors():
    with pytest.raises(TypeError, match=r"^max_width must be an integer, not 2.0$"):
        LineBuffer(unsigned(8), 2.0)
    with pytest.raises(ValueError, match=r"^max_width must be between 1 and 4096, not 0$"):
        LineBuffer(unsigned(8), 0)
    with pytest.raises(ValueError, match=r"^max_width must be between 1 and 4096, not 4097$"):
        LineBuffer(unsigned(8), 4097)
    with pytest.raises(TypeError,
                       match=r"^Line buffer shape must be a shape-like object, not 'x'$"):
        LineBuffer("x", 16)


@pytest.mark.parametrize("width", [1, 3])
def test_write_enable(width):
    """With ``w_en`` low a row is read but not written: the row before it is read again
    one row later (what VerticalWindow does in its flush rows)."""
    dut = LineBuffer(unsigned(8), 4)
    rows = [[10 * y + x for x in range(width)] for y in range(5)]
    written = [True, True, False, False, True]
    got = []

    async def bench(ctx):
        for y, row in enumerate(rows):
            got.append([])
            for x, v in enumerate(row):
                ctx.set(dut.en, 1)
                ctx.set(dut.w_en, written[y])
                ctx.set(dut.addr, x)
                ctx.set(dut.w_data, v)
                await ctx.tick()
                got[-1].append(ctx.get(dut.r_data))

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    assert got[1] == rows[0] and got[2] == rows[1]
    assert got[3] == rows[1] and got[4] == rows[1]       # rows 2 and 3 were not written
