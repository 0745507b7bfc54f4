"""RegisterFile: AXI4-Lite reads and writes, byte strobes, sticky bits, errors."""

import pytest
from amaranth.sim import Simulator

from ridgeflow.hdl.memory.axi_lite import RESP_OKAY, RESP_SLVERR, Field, Register, RegisterFile

REGS = [Register("control", 0x0, 8, "rw", reset=1),
        Register("size", 0x4, 32, "rw", reset=0x00300040),
        Register("counter", 0x8, 16, "ro"),
        Register("status", 0xC, 4, "w1c")]


async def write(ctx, bus, addr, data, strb=0xF, delay_w=0):
    ctx.set(bus.awaddr, addr)
    ctx.set(bus.awvalid, 1)
    ctx.set(bus.wdata, data)
    ctx.set(bus.wstrb, strb)
    ctx.set(bus.wvalid, int(delay_w == 0))
    ctx.set(bus.bready, 1)
    aw = w = False
    for cycle in range(50):
        if cycle == delay_w:
            ctx.set(bus.wvalid, 1)
        _, _, awr, wr, bv, br = await ctx.tick().sample(bus.awready, bus.wready,
                                                        bus.bvalid, bus.bresp)
        if awr:
            aw = True
            ctx.set(bus.awvalid, 0)
        if wr:
            w = True
            ctx.set(bus.wvalid, 0)
        if bv:
            ctx.set(bus.bready, 0)
            assert aw and w
            return br
    raise TimeoutError


async def read(ctx, bus, addr):
    ctx.set(bus.araddr, addr)
    ctx.set(bus.arvalid, 1)
    ctx.set(bus.rready, 1)
    for _ in range(50):
        _, _, arr, rv, rd, rr = await ctx.tick().sample(bus.arready, bus.rvalid,
                                                        bus.rdata, bus.rresp)
        if arr:
            ctx.set(bus.arvalid, 0)
        if rv:
            ctx.set(bus.rready, 0)
            return rd, rr
    raise TimeoutError


def test_register_file():
    dut = RegisterFile(REGS)
    log = {}

    async def bench(ctx):
        b = dut.bus
        log["reset"] = [await read(ctx, b, a) for a in (0x0, 0x4)]
        assert await write(ctx, b, 0x4, 0x12345678) == RESP_OKAY
        assert await write(ctx, b, 0x4, 0xAABBCCDD, strb=0b0100, delay_w=3) == RESP_OKAY
        log["size"] = await read(ctx, b, 0x4)
        log["size_out"] = ctx.get(dut.size)
        ctx.set(dut.counter, 0xBEEF)
        log["counter"] = await read(ctx, b, 0x8)
        ctx.set(dut.status, 0b0101)
        await ctx.tick()
        ctx.set(dut.status, 0)
        log["status"] = await read(ctx, b, 0xC)
        assert await write(ctx, b, 0xC, 0b0001) == RESP_OKAY
        log["status_after"] = await read(ctx, b, 0xC)
        log["unmapped_w"] = await write(ctx, b, 0x40, 1)
        log["unmapped_r"] = await read(ctx, b, 0x40)
        log["ro_write"] = await write(ctx, b, 0x8, 0)

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    assert log["reset"] == [(1, RESP_OKAY), (0x00300040, RESP_OKAY)]
    assert log["size"] == (0x12BB5678, RESP_OKAY) and log["size_out"] == 0x12BB5678
    assert log["counter"] == (0xBEEF, RESP_OKAY)
    assert log["status"] == (0b0101, RESP_OKAY)
    assert log["status_after"] == (0b0100, RESP_OKAY)
    assert log["unmapped_w"] == RESP_SLVERR and log["unmapped_r"] == (0, RESP_SLVERR)
    assert log["ro_write"] == RESP_OKAY


def test_register_validation():
    with pytest.raises(ValueError, match="not 32-bit aligned"):
        Register("x", 0x2)
    with pytest.raises(ValueError, match="duplicate name or address"):
        RegisterFile([Register("a", 0), Register("b", 0)])
    with pytest.raises(ValueError, match="access must be rw, ro, w1c or const, not .wo."):
        Register("x", 0, access="wo")


def test_w1c_clear_pulse():
    dut = RegisterFile(REGS)
    seen = []

    async def bench(ctx):
        b = dut.bus
        ctx.set(b.awaddr, 0xC)
        ctx.set(b.awvalid, 1)
        ctx.set(b.wdata, 0b0110)
        ctx.set(b.wstrb, 0xF)
        ctx.set(b.wvalid, 1)
        ctx.set(b.bready, 1)
        for _ in range(6):
            _, _, clr = await ctx.tick().sample(dut.status_clear)
            seen.append(clr)
            ctx.set(b.awvalid, 0)
            ctx.set(b.wvalid, 0)

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    assert seen.count(0b0110) == 1 and set(seen) <= {0, 0b0110}


FIELDED = [Register("size", 0x0, 32, "rw", reset=0x00180020,
                    fields=(Field("width", 0, 12), Field("height", 16, 12))),
           Register("ident", 0x4, 32, "const", reset=0x52464C57),
           Register("flags", 0x8, 6, "w1c", fields=(Field("a", 0, 1), Field("b", 4, 2)))]


def test_fields_and_constants():
    """Bits outside every field read 0 and keep 0 when written; a const register reads
    its reset value whatever is written; a w1c register reads only its fields."""
    dut = RegisterFile(FIELDED)
    log = {}

    async def bench(ctx):
        b = dut.bus
        log["size0"] = await read(ctx, b, 0x0)
        assert await write(ctx, b, 0x0, 0xFFFFFFFF) == RESP_OKAY
        log["size1"] = await read(ctx, b, 0x0)
        log["size_out"] = ctx.get(dut.size)
        assert await write(ctx, b, 0x0, 0xABCD1234, strb=0b0011) == RESP_OKAY
        log["size2"] = await read(ctx, b, 0x0)
        log["ident0"] = await read(ctx, b, 0x4)
        assert await write(ctx, b, 0x4, 0) == RESP_OKAY
        log["ident1"] = await read(ctx, b, 0x4)
        ctx.set(dut.flags, 0b111111)
        await ctx.tick()
        ctx.set(dut.flags, 0)
        log["flags0"] = await read(ctx, b, 0x8)
        assert await write(ctx, b, 0x8, 0b010001) == RESP_OKAY
        log["flags1"] = await read(ctx, b, 0x8)

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    assert not hasattr(dut, "ident")
    assert log["size0"] == (0x00180020, RESP_OKAY)
    assert log["size1"] == (0x0FFF0FFF, RESP_OKAY) and log["size_out"] == 0x0FFF0FFF
    assert log["size2"] == (0x0FFF0234, RESP_OKAY)
    assert log["ident0"] == log["ident1"] == (0x52464C57, RESP_OKAY)
    assert log["flags0"] == (0b110001, RESP_OKAY)
    assert log["flags1"] == (0b100000, RESP_OKAY)


def test_field_validation():
    with pytest.raises(ValueError, match=r"register r: field b \(bits 4..11\) outside its 8 bits"):
        Register("r", 0, 8, fields=(Field("b", 4, 8),))
    with pytest.raises(ValueError, match="register r: field b overlaps another"):
        Register("r", 0, 32, fields=(Field("a", 0, 8), Field("b", 4, 8)))
    with pytest.raises(ValueError, match=r"register r: reset 0x100 sets bits outside its fields"):
        Register("r", 0, 32, reset=0x100, fields=(Field("a", 0, 8),))
