"""The sensor's register file against its SystemRDL source, field by field.

The expectations are read from the compiled SystemRDL model itself (systemrdl-compiler's
nodes: offsets, bit ranges, sw/hw access, onwrite, reset), not from the Python table built
from it, and checked on the Amaranth block the sensor elaborates, over its AXI4-Lite port.
"""

import pytest
from amaranth.sim import Simulator
from systemrdl import RDLCompiler
from systemrdl.rdltypes import AccessType, OnWriteType

from ridgeflow.hdl.memory.axi_lite import RESP_OKAY, RESP_SLVERR
from ridgeflow.hdl.sensor.core import REGISTERS, SENSOR_ID, STATUS_BITS, Sensor
from ridgeflow.hdl.sensor.register_map import RDL_PATH, compile_register_map, field_access

W, H = 28, 12


def rdl_fields(max_width, max_height):
    """[(register, offset, field, lsb, width, sw, hw, onwrite, hwset, reset)] from the RDL."""
    out = []
    for reg in compile_register_map(max_width, max_height).top.registers():
        for f in reg.fields():
            out.append((reg.inst_name, reg.address_offset, f.inst_name, f.lsb, f.width,
                        f.get_property("sw"), f.get_property("hw"), f.get_property("onwrite"),
                        f.get_property("hwset"), f.get_property("reset")))
    return out


def test_the_sensor_register_file_is_the_rdl():
    """Every field of the RDL is a field of the sensor's register file, with its offset,
    bits, access and reset; and nothing else is."""
    sensor = Sensor("paper", W, H, store="onchip")
    regs = {r.name: r for r in sensor.registers}
    got = set()
    for reg, off, name, lsb, width, sw, hw, onwrite, hwset, reset in rdl_fields(W, H):
        r = regs[reg]
        assert r.addr == off, reg
        f = next(f for f in r.fields if f.name == name)
        assert (f.lsb, f.width) == (lsb, width), (reg, name)
        if sw == AccessType.r and hw == AccessType.na:
            assert r.access == "const" and (r.reset >> lsb) & ((1 << width) - 1) == reset
        elif sw == AccessType.r:
            assert r.access == "ro"
        elif onwrite == OnWriteType.woclr:
            assert r.access == "w1c" and hwset
        else:
            assert sw == AccessType.rw and r.access == "rw"
            assert (r.reset >> lsb) & ((1 << width) - 1) == reset, (reg, name)
        got.add((reg, name))
    assert got == {(r.name, f.name) for r in sensor.registers for f in r.fields}
    # The maxima are the RDL's parameters.
    assert regs["max_size"].reset == W | H << 16 == regs["frame_size"].reset
    assert SENSOR_ID == 0x52464C57 and STATUS_BITS[0] == "short_line"
    assert [r.name for r in REGISTERS][:4] == ["id", "max_size", "control", "frame_size"]


async def _write(ctx, bus, addr, data):
    ctx.set(bus.awaddr, addr)
    ctx.set(bus.awvalid, 1)
    ctx.set(bus.wdata, data)
    ctx.set(bus.wstrb, 0xF)
    ctx.set(bus.wvalid, 1)
    ctx.set(bus.bready, 1)
    for _ in range(50):
        _, _, awr, bv, br = await ctx.tick().sample(bus.awready, bus.bvalid, bus.bresp)
        if awr:
            ctx.set(bus.awvalid, 0)
            ctx.set(bus.wvalid, 0)
        if bv:
            ctx.set(bus.bready, 0)
            return br
    raise TimeoutError


async def _read(ctx, bus, addr):
    ctx.set(bus.araddr, addr)
    ctx.set(bus.arvalid, 1)
    ctx.set(bus.rready, 1)
    for _ in range(50):
        _, _, arr, rv, rd, rr = await ctx.tick().sample(bus.arready, bus.rvalid, bus.rdata,
                                                        bus.rresp)
        if arr:
            ctx.set(bus.arvalid, 0)
        if rv:
            ctx.set(bus.rready, 0)
            return rd, rr
    raise TimeoutError


def test_the_register_file_behaves_as_the_rdl_says():
    """Over the bus, per field: reset values, software writes (all ones, then zeros), the
    values the core drives, sticky bits set by the core and cleared by writing 1."""
    from ridgeflow.hdl.memory.axi_lite import RegisterFile
    sensor = Sensor("paper", W, H, store="onchip")
    dut = RegisterFile(sensor.registers, addr_width=8)
    fields = rdl_fields(W, H)
    regs = sorted({(reg, off) for reg, off, *_ in fields}, key=lambda r: r[1])
    errors = []

    async def bench(ctx):
        b = dut.bus
        # The core drives its inputs with a pattern per register.
        for reg, off in regs:
            r = next(x for x in sensor.registers if x.name == reg)
            if r.access == "ro":
                ctx.set(getattr(dut, reg), (0xA5C3_5A3C ^ off) & ((1 << r.width) - 1))
        for reg, off in regs:
            mine = [f for f in fields if f[0] == reg]
            word0, resp = await _read(ctx, b, off)
            assert resp == RESP_OKAY
            ones = [await _write(ctx, b, off, 0xFFFFFFFF), (await _read(ctx, b, off))[0]]
            zeros = [await _write(ctx, b, off, 0), (await _read(ctx, b, off))[0]]
            for _, _, name, lsb, width, sw, hw, onwrite, hwset, reset in mine:
                def bits(w):
                    return (w >> lsb) & ((1 << width) - 1)
                if hw == AccessType.w:
                    want0 = bits((0xA5C3_5A3C ^ off))
                elif hwset:
                    want0 = 0
                else:
                    want0 = reset
                after_ones = (1 << width) - 1 if sw == AccessType.rw and not hwset else want0
                after_zeros = 0 if sw == AccessType.rw and not hwset else want0
                got = (bits(word0), bits(ones[1]), bits(zeros[1]))
                if got != (want0, after_ones, after_zeros) or ones[0] != RESP_OKAY:
                    errors.append(f"{reg}.{name}: read {got}, expected "
                                  f"{(want0, after_ones, after_zeros)}")
            if any(f[8] for f in mine):         # sticky: set by a pulse, cleared by a 1
                ctx.set(getattr(dut, reg), 0b101)
                await ctx.tick()
                ctx.set(getattr(dut, reg), 0)
                set_, _ = await _read(ctx, b, off)
                await _write(ctx, b, off, 0b001)
                left, _ = await _read(ctx, b, off)
                if (set_, left) != (0b101, 0b100):
                    errors.append(f"{reg}: sticky {set_:#b} then {left:#b} after clearing bit 0")
        # A hole in the map answers SLVERR.
        hole = max(off for _, off in regs) + 4
        errors.extend([] if (await _read(ctx, b, hole))[1] == RESP_SLVERR
                      else [f"read of unmapped {hole:#x} answered OKAY"])

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    assert not errors, "\n".join(errors)


def test_unsupported_access_is_rejected(tmp_path):
    src = tmp_path / "bad.rdl"
    src.write_text("addrmap bad { reg { field { sw = w; hw = r; } go[0:0] = 0; } kick @ 0; };")
    rdlc = RDLCompiler()
    rdlc.compile_file(str(src))
    root = rdlc.elaborate("bad")
    field = root.top.registers()[0].fields()[0]
    with pytest.raises(ValueError, match=r"register kick field go: access sw=w hw=r "
                                         r"onwrite=None hwset=False is not one the register "
                                         r"file implements"):
        field_access(field)


def test_the_rdl_source_is_beside_the_module():
    assert RDL_PATH.name == "registers.rdl" and RDL_PATH.exists()
    with pytest.raises(ValueError, match=r"max_width must be an integer in \[1, 65535\], not 0"):
        compile_register_map(0, 480)
