"""An AXI4-Lite slave register block.

:class:`RegisterFile` serves a table of 32-bit registers on an AXI4-Lite
port (flat member names, as Xilinx IP uses them: ``awaddr``, ``awvalid``,
...).  Each :class:`Register` is

- ``rw``: written by the bus (byte strobes honoured), its value is an output
  of the block (``<name>`` member, ``Out(width)``), reset to ``reset``;
- ``ro``: read from an input of the block (``<name>`` member, ``In(width)``);
- ``w1c``: sticky status bits: an input pulse ``<name>`` sets a bit, writing
  1 to it from the bus clears it; ``<name>_clear`` (``Out(width)``) pulses the
  bits written with 1 for one clock, so that a source with sticky flags of its
  own can clear them too; ``<name>_flags`` (``Out(width)``) are the sticky bits
  (what a read returns);
- ``const``: reads its ``reset`` value (no member).

A register may name its bit fields (:class:`Field`, as a SystemRDL description
does, see :mod:`ridgeflow.hdl.sensor.register_map`): bits outside every field
read 0 and ignore writes.  Without fields the register is one field of its
width.

One transaction at a time per direction; a write completes 2 clocks after
both address and data are offered, a read returns its data 2 clocks after the
address.  Unmapped addresses read 0 and answer SLVERR.
"""

from dataclasses import dataclass

from amaranth.hdl import Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["AXI4LiteSignature", "Field", "Register", "RegisterFile", "ACCESS",
           "RESP_OKAY", "RESP_SLVERR"]

RESP_OKAY = 0b00
RESP_SLVERR = 0b10
#: The access kinds of a :class:`Register`.
ACCESS = ("rw", "ro", "w1c", "const")


class AXI4LiteSignature(wiring.Signature):
    """AXI4-Lite, seen from the master (a slave uses ``In(AXI4LiteSignature(...))``)."""

    def __init__(self, addr_width=12, data_width=32):
        if data_width not in (32, 64):
            raise ValueError(f"AXI4-Lite data width must be 32 or 64, not {data_width!r}")
        if not isinstance(addr_width, int) or not 2 <= addr_width <= 64:
            raise ValueError(f"addr_width must be an integer in [2, 64], not {addr_width!r}")
        self.addr_width, self.data_width = addr_width, data_width
        super().__init__({
            "awaddr": Out(addr_width), "awprot": Out(3), "awvalid": Out(1), "awready": In(1),
            "wdata": Out(data_width), "wstrb": Out(data_width // 8), "wvalid": Out(1),
            "wready": In(1),
            "bresp": In(2), "bvalid": In(1), "bready": Out(1),
            "araddr": Out(addr_width), "arprot": Out(3), "arvalid": Out(1), "arready": In(1),
            "rdata": In(data_width), "rresp": In(2), "rvalid": In(1), "rready": Out(1),
        })


@dataclass(frozen=True)
class Field:
    """Bits ``lsb .. lsb + width - 1`` of a register, named."""
    name: str
    lsb: int
    width: int
    doc: str = ""

    @property
    def mask(self):
        return ((1 << self.width) - 1) << self.lsb


@dataclass(frozen=True)
class Register:
    name: str
    addr: int
    width: int = 32
    access: str = "rw"          # "rw", "ro", "w1c" or "const"
    reset: int = 0
    doc: str = ""
    fields: tuple = ()          # of Field; () is one field of the whole width

    def __post_init__(self):
        if self.access not in ACCESS:
            raise ValueError(f"register {self.name}: access must be rw, ro, w1c or const, "
                             f"not {self.access!r}")
        if self.addr % 4:
            raise ValueError(f"register {self.name}: address {self.addr:#x} is not "
                             f"32-bit aligned")
        if not 1 <= self.width <= 32:
            raise ValueError(f"register {self.name}: width must be 1..32, not {self.width}")
        used = 0
        for f in self.fields:
            if f.width < 1 or f.lsb < 0 or f.lsb + f.width > self.width:
                raise ValueError(f"register {self.name}: field {f.name} (bits {f.lsb}.."
                                 f"{f.lsb + f.width - 1}) outside its {self.width} bits")
            if used & f.mask:
                raise ValueError(f"register {self.name}: field {f.name} overlaps another")
            used |= f.mask
        if self.reset & ~self.mask:
            raise ValueError(f"register {self.name}: reset {self.reset:#x} sets bits "
                             f"outside its fields")

    @property
    def mask(self):
        """The bits of the register's fields."""
        if not self.fields:
            return (1 << self.width) - 1
        return sum(f.mask for f in self.fields)


class RegisterFile(wiring.Component):
    """Registers on an AXI4-Lite slave port.

    Parameters
    ----------
    registers : list of Register
    addr_width : int

    Members
    -------
    bus : In(AXI4LiteSignature(addr_width))
    <name> : Out(width) for rw registers, In(width) for ro and w1c registers.
    <name>_clear : Out(width) for w1c registers
        The bits written with 1, for one clock.
    <name>_flags : Out(width) for w1c registers
        The sticky bits.
    """

    def __init__(self, registers, addr_width=12):
        names, addrs = set(), set()
        for r in registers:
            if r.name in names or r.addr in addrs:
                raise ValueError(f"register {r.name} at {r.addr:#x}: duplicate name or address")
            if r.addr >= 1 << addr_width:
                raise ValueError(f"register {r.name}: address {r.addr:#x} beyond "
                                 f"addr_width {addr_width}")
            names.add(r.name)
            addrs.add(r.addr)
        self.registers = list(registers)
        members = {"bus": In(AXI4LiteSignature(addr_width))}
        for r in registers:
            if r.access == "const":
                continue
            members[r.name] = Out(r.width, init=r.reset) if r.access == "rw" else In(r.width)
            if r.access == "w1c":
                members[f"{r.name}_clear"] = Out(r.width)
                members[f"{r.name}_flags"] = Out(r.width)
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        bus = self.bus
        sticky = {}
        for r in self.registers:
            if r.access == "w1c":
                sticky[r.name] = Signal(r.width, name=f"{r.name}_sticky")

        # -- writes ------------------------------------------------------------
        clear = {name: Signal(len(s), name=f"{name}_clear") for name, s in sticky.items()}
        with m.If(bus.bvalid & bus.bready):
            m.d.sync += bus.bvalid.eq(0)
        take_w = bus.awvalid & bus.wvalid & ~bus.bvalid & ~bus.awready
        m.d.sync += [bus.awready.eq(take_w), bus.wready.eq(take_w)]
        with m.If(bus.awready):                       # the cycle the write is accepted
            m.d.sync += [bus.bvalid.eq(1), bus.bresp.eq(RESP_SLVERR)]
            word = bus.awaddr[2:]
            for r in self.registers:
                with m.If(word == r.addr // 4):
                    m.d.sync += bus.bresp.eq(RESP_OKAY)
                    if r.access == "rw":
                        reg = getattr(self, r.name)
                        bits = []
                        for b in range((r.width + 7) // 8):
                            for lo, hi in _runs(r.mask, 8 * b, min(8 * b + 8, r.width)):
                                bits.append((b, reg[lo:hi], bus.wdata[lo:hi]))
                        for b, dst, src in bits:
                            with m.If(bus.wstrb[b]):
                                m.d.sync += dst.eq(src)
                    elif r.access == "w1c":
                        m.d.comb += clear[r.name].eq(bus.wdata[:r.width])
        for r in self.registers:
            if r.access == "w1c":
                s = sticky[r.name]
                m.d.sync += s.eq((s & ~clear[r.name]) | getattr(self, r.name))
                m.d.comb += [getattr(self, f"{r.name}_clear").eq(clear[r.name]),
                             getattr(self, f"{r.name}_flags").eq(s)]

        # -- reads -------------------------------------------------------------
        with m.If(bus.rvalid & bus.rready):
            m.d.sync += bus.rvalid.eq(0)
        take_r = bus.arvalid & ~bus.rvalid & ~bus.arready
        m.d.sync += bus.arready.eq(take_r)
        with m.If(bus.arready):
            m.d.sync += [bus.rvalid.eq(1), bus.rdata.eq(0), bus.rresp.eq(RESP_SLVERR)]
            word = bus.araddr[2:]
            for r in self.registers:
                if r.access == "const":
                    value = r.reset
                else:
                    value = sticky[r.name] if r.access == "w1c" else getattr(self, r.name)
                    if r.mask != (1 << r.width) - 1:
                        value = value & r.mask
                with m.If(word == r.addr // 4):
                    m.d.sync += [bus.rdata.eq(value), bus.rresp.eq(RESP_OKAY)]
        return m


def _runs(mask, lo, hi):
    """The runs of set bits of ``mask`` within bits ``lo .. hi - 1``: [(start, end)]."""
    runs, start = [], None
    for b in range(lo, hi + 1):
        if b < hi and mask >> b & 1:
            start = b if start is None else start
        elif start is not None:
            runs.append((start, b))
            start = None
    return runs
