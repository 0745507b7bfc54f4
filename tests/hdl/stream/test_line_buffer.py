# amaranth: UnusedElaboratable=no
import numpy as np
import pytest
from amaranth.hdl import Module, signed, unsigned
from amaranth.lib import data
from amaranth.sim import Simulator

from ridgeflow.hdl.stream.line_buffer import LineBuffer


def ref_line_buffer(values, width, read_latency=1):
    """r_data after each enabled clock: the value one row (``width`` writes) earlier,
    read ``read_latency - 1`` enabled clocks before."""
    lag = width + read_latency - 1
    return [values[k - lag] if k >= lag else None for k in range(len(values))]


def rtl_line_buffer(shape, max_width, width, values, stall, seed, read_latency=1):
    """Write ``values`` row by row (``addr`` = column); r_data after each enabled clock."""
    dut = LineBuffer(shape, max_width, read_latency=read_latency)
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
@pytest.mark.parametrize("read_latency", [1, 2])
def test_row_delay(shape, max_width, width, stall, read_latency):
    rng = np.random.default_rng(width)
    lo, hi = (-128, 128) if shape.signed else (0, 1 << shape.width)
    values = [int(v) for v in rng.integers(lo, hi, width * 6)]
    got = rtl_line_buffer(shape, max_width, width, values, stall, 1, read_latency)
    ref = ref_line_buffer(values, width, read_latency)
    lag = width + read_latency - 1
    assert got[lag:] == ref[lag:]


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


def test_separate_write_address_ports():
    assert not hasattr(LineBuffer(unsigned(8), 16), "w_addr")
    dut = LineBuffer(unsigned(8), 16, separate_w_addr=True)
    assert dut.separate_w_addr and len(dut.w_addr) == 4
    with pytest.raises(TypeError, match=r"^separate_w_addr must be a bool, not 1$"):
        LineBuffer(unsigned(8), 16, separate_w_addr=1)


def _drive_separate(dut, steps):
    """Drive a ``separate_w_addr`` line buffer one clock per ``(en, w_en, addr, w_addr,
    w_data)`` step; returns ``r_data`` after each clock."""
    got = []

    async def bench(ctx):
        for en, w_en, addr, w_addr, w_data in steps:
            ctx.set(dut.en, en)
            ctx.set(dut.w_en, w_en)
            ctx.set(dut.addr, addr)
            ctx.set(dut.w_addr, w_addr)
            ctx.set(dut.w_data, w_data)
            await ctx.tick()
            got.append(ctx.get(dut.r_data))

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    return got


def test_separate_write_address_timing():
    """A write at ``w_addr`` is not seen by a read of that address on the same clock
    (the old word), and is seen on the next one; ``w_en`` and ``en`` qualify it."""
    dut = LineBuffer(unsigned(8), 4, separate_w_addr=True)
    # (en, w_en, addr, w_addr, w_data)
    got = _drive_separate(dut, [
        (1, 1, 0, 0, 11), (1, 1, 0, 1, 22), (1, 1, 1, 2, 33), (1, 1, 0, 0, 44),
        (1, 0, 0, 1, 55), (0, 1, 0, 1, 66), (1, 1, 1, 3, 77), (1, 1, 0, 2, 88),
        (1, 1, 2, 0, 99), (1, 1, 3, 3, 0)])
    # Reads: 0 (empty), 11, 22, 11 (44 is written on that clock), 44, held, 22 (55 and 66
    # were not written), 44, 88, 77.
    assert got == [0, 11, 22, 11, 44, 44, 22, 44, 88, 77]


@pytest.mark.parametrize("width", [2, 3, 7, 16])
@pytest.mark.parametrize("stall", [0.0, 0.4])
def test_delayed_write_chain(width, stall):
    """Line buffer 2 written one enabled clock late, at the previous column, with line
    buffer 1's r_data (as in VerticalWindow): it delays by two rows, width >= 2."""
    lb1 = LineBuffer(unsigned(8), 16)
    lb2 = LineBuffer(unsigned(8), 16, separate_w_addr=True)
    m = Module()
    m.submodules.lb1, m.submodules.lb2 = lb1, lb2
    m.d.comb += lb2.w_data.eq(lb1.r_data)
    rng = np.random.default_rng(width)
    values = [int(v) for v in rng.integers(0, 256, width * 6)]
    got1, got2 = [], []

    async def bench(ctx):
        k = 0
        prev = None                     # column of the previous enabled clock
        while k < len(values):
            en = not (stall and rng.random() < stall)
            for lb in (lb1, lb2):
                ctx.set(lb.en, en)
                ctx.set(lb.addr, k % width)
            ctx.set(lb2.w_addr, prev or 0)
            ctx.set(lb2.w_en, prev is not None)
            ctx.set(lb1.w_data, values[k])
            await ctx.tick()
            if en:
                got1.append(ctx.get(lb1.r_data))
                got2.append(ctx.get(lb2.r_data))
                prev = k % width
                k += 1

    sim = Simulator(m)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    assert got1[width:] == values[:-width]
    assert got2[2 * width:] == values[:-2 * width]


def test_read_latency_option():
    assert LineBuffer(unsigned(8), 16).read_latency == 1
    assert LineBuffer(unsigned(8), 16, read_latency=2).read_latency == 2
    for bad in (0, 3):
        with pytest.raises(ValueError, match=rf"^read_latency must be 1 or 2, not {bad}$"):
            LineBuffer(unsigned(8), 16, read_latency=bad)
    for bad in (True, 2.0, "2"):
        with pytest.raises(TypeError, match=r"^read_latency must be an integer, not "):
            LineBuffer(unsigned(8), 16, read_latency=bad)


def test_read_latency_2_timing():
    """With ``read_latency=2`` r_data is the word read on the enabled clock before the
    last one (the write-before-read order of ``test_separate_write_address_timing``),
    held while ``en`` is low, one enabled clock later than with ``read_latency=1``."""
    dut = LineBuffer(unsigned(8), 4, separate_w_addr=True, read_latency=2)
    # As in test_separate_write_address_timing, with a second clock of en low and a
    # last read.
    got = _drive_separate(dut, [
        (1, 1, 0, 0, 11), (1, 1, 0, 1, 22), (1, 1, 1, 2, 33), (1, 1, 0, 0, 44),
        (1, 0, 0, 1, 55), (0, 1, 0, 1, 66), (0, 1, 3, 1, 67), (1, 1, 1, 3, 77),
        (1, 1, 0, 2, 88), (1, 1, 2, 0, 99), (1, 1, 3, 3, 0), (1, 0, 0, 0, 0)])
    # Reads as with read_latency=1 (0, 11, 22, 11, 44, -, -, 22, 44, 88, 77), each one
    # enabled clock later; the first r_data is the register's initial 0.
    assert got == [0, 0, 11, 22, 11, 11, 11, 44, 22, 44, 88, 77]


@pytest.mark.parametrize("width", [3, 4, 7, 16])
@pytest.mark.parametrize("stall", [0.0, 0.3, 0.7])
@pytest.mark.parametrize("collision_free", [False, True])
def test_read_latency_2_read_modify_write(width, stall, collision_free):
    """The word read at a column on enabled clock i is on r_data after clock i + 1 and
    written back plus one on clock i + 2 (VerticalWindow's loop, row 0 writing 1): the
    read of the next row, on clock i + width, sees it for width >= 3, whatever clocks
    with ``en`` low come between; r_data holds on those."""
    dut = LineBuffer(unsigned(8), 16, separate_w_addr=True, read_latency=2,
                     collision_free=collision_free)
    rng = np.random.default_rng(width + int(10 * stall))
    rows = 6
    got = []                            # r_data at enabled clock i + 2: the word read at i

    async def bench(ctx):
        held = None
        j = 0                           # enabled clocks so far
        while j < width * rows + 2:
            en = not (stall and rng.random() < stall)
            word = ctx.get(dut.r_data)
            if held is not None:
                assert word == held     # r_data holds while en is low
            i = j - 2                   # the word on r_data was read on enabled clock i
            ctx.set(dut.en, en)
            ctx.set(dut.addr, j % width)
            ctx.set(dut.w_en, i >= 0)
            ctx.set(dut.w_addr, max(i, 0) % width)
            ctx.set(dut.w_data, 1 if i < width else (word + 1) % 256)
            await ctx.tick()
            if en:
                if i >= 0:
                    got.append(word)
                j += 1
                held = None
            else:
                held = word

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    # Row n >= 1 reads n (row 0 wrote 1, each row one more).
    assert got[width:] == [i // width for i in range(width, len(got))]


def test_collision_free_option():
    """``collision_free`` marks every memory ``no_rw_check`` (no read-before-write
    emulation in Yosys); it needs ``separate_w_addr`` and changes nothing in simulation."""
    from amaranth.back import rtlil
    assert not LineBuffer(unsigned(8), 16, separate_w_addr=True).collision_free
    dut = LineBuffer(unsigned(8), 16, separate_w_addr=True, collision_free=True)
    assert dut.collision_free
    # 20 bits at 2048 words: slices of 9, 9 and 2 bits, each marked.
    wide = LineBuffer(unsigned(20), 2048, separate_w_addr=True, collision_free=True)
    assert rtlil.convert(wide).count("attribute \\no_rw_check 1") == 3
    assert "no_rw_check" not in rtlil.convert(LineBuffer(unsigned(20), 2048,
                                                         separate_w_addr=True))
    with pytest.raises(ValueError, match=r"^collision_free requires separate_w_addr"):
        LineBuffer(unsigned(8), 16, collision_free=True)
    with pytest.raises(TypeError, match=r"^collision_free must be a bool, not 1$"):
        LineBuffer(unsigned(8), 16, separate_w_addr=True, collision_free=1)
