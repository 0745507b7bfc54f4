"""AXI4 memory-mapped interfaces: the master port signature and burst payloads.

:class:`AXI4Signature` is the full AXI4 interface (five channels AW, W, B, AR,
R) seen from the master, with flat member names as Xilinx IP uses them
(``awvalid``, ``araddr``, ...), so a component member ``axi`` exports as
``axi__awvalid`` etc. (Verilator: ``axi___05Fawvalid``).  Signals of AXI4
that the masters of this project hold constant are still present (``awlock``,
``awcache``, ``awprot``, ``awqos`` and their AR twins), so the port connects
to an interconnect or a memory controller without adapters; ``AxREGION`` and
``AxUSER``/``xUSER`` are left out (optional in AXI4, default 0).

:func:`burst_layout` is the payload of an internal burst request (address and
``AxLEN``) between a channel and an arbiter; :func:`write_beat_layout` the
payload of a write data beat.
"""

from amaranth.hdl import unsigned
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

__all__ = ["AXI4Signature", "burst_layout", "write_beat_layout", "axsize",
           "BURST_INCR", "RESP_OKAY", "CACHE_NORMAL_BUFFERABLE"]

#: ``AxBURST`` of an incrementing burst.
BURST_INCR = 0b01
#: ``xRESP`` of a normal access.
RESP_OKAY = 0b00
#: ``AxCACHE`` "normal non-cacheable bufferable" (what DMA engines send to DDR).
CACHE_NORMAL_BUFFERABLE = 0b0011


def _check_power_of_two(name, value, lo, hi):
    if not isinstance(value, int) or not lo <= value <= hi or value & (value - 1):
        raise ValueError(f"{name} must be a power of two in [{lo}, {hi}], not {value!r}")


def axsize(data_width):
    """``AxSIZE`` of full-width beats: log2 of the bytes per beat."""
    _check_power_of_two("data_width", data_width, 8, 1024)
    return (data_width // 8).bit_length() - 1


def burst_layout(addr_width):
    """A burst request: byte ``addr`` of the first beat and ``len`` = beats - 1 (``AxLEN``)."""
    return data.StructLayout({"addr": unsigned(addr_width), "len": unsigned(8)})


def write_beat_layout(data_width):
    """A write data beat: ``data``, byte enables ``strb`` and ``last`` (the final beat of a
    burst on the W channel; of a whole run at a :class:`~ridgeflow.hdl.memory.burst_writer.BurstWriter` input)."""
    return data.StructLayout({"data": unsigned(data_width), "strb": unsigned(data_width // 8),
                              "last": unsigned(1)})


class AXI4Signature(wiring.Signature):
    """Full AXI4 memory-mapped interface, master's view.

    Parameters
    ----------
    addr_width : int
        Byte address width, 12..64.
    data_width : int
        Data bus width in bits, a power of two, 8..1024.
    id_width : int
        Transaction ID width, 1..16.

    Members
    -------
    awid, awaddr, awlen, awsize, awburst, awlock, awcache, awprot, awqos, awvalid : Out
    awready : In
    wdata, wstrb, wlast, wvalid : Out
    wready : In
    bid, bresp, bvalid : In
    bready : Out
    arid, araddr, arlen, arsize, arburst, arlock, arcache, arprot, arqos, arvalid : Out
    arready : In
    rid, rdata, rresp, rlast, rvalid : In
    rready : Out
    """

    def __init__(self, *, addr_width, data_width, id_width):
        if not isinstance(addr_width, int) or not 12 <= addr_width <= 64:
            raise ValueError(f"addr_width must be an integer in [12, 64], not {addr_width!r}")
        _check_power_of_two("data_width", data_width, 8, 1024)
        if not isinstance(id_width, int) or not 1 <= id_width <= 16:
            raise ValueError(f"id_width must be an integer in [1, 16], not {id_width!r}")
        self.addr_width, self.data_width, self.id_width = addr_width, data_width, id_width
        members = {}
        for ch in ("aw", "ar"):
            members.update({
                f"{ch}id": Out(id_width), f"{ch}addr": Out(addr_width), f"{ch}len": Out(8),
                f"{ch}size": Out(3), f"{ch}burst": Out(2), f"{ch}lock": Out(1),
                f"{ch}cache": Out(4), f"{ch}prot": Out(3), f"{ch}qos": Out(4),
                f"{ch}valid": Out(1), f"{ch}ready": In(1),
            })
            if ch == "aw":
                members.update({
                    "wdata": Out(data_width), "wstrb": Out(data_width // 8), "wlast": Out(1),
                    "wvalid": Out(1), "wready": In(1),
                    "bid": In(id_width), "bresp": In(2), "bvalid": In(1), "bready": Out(1),
                })
        members.update({
            "rid": In(id_width), "rdata": In(data_width), "rresp": In(2), "rlast": In(1),
            "rvalid": In(1), "rready": Out(1),
        })
        super().__init__(members)

    def __eq__(self, other):
        return (type(other) is AXI4Signature and
                (self.addr_width, self.data_width, self.id_width) ==
                (other.addr_width, other.data_width, other.id_width))

    def __hash__(self):
        return hash((AXI4Signature, self.addr_width, self.data_width, self.id_width))

    def __repr__(self):
        return (f"AXI4Signature(addr_width={self.addr_width}, data_width={self.data_width}, "
                f"id_width={self.id_width})")
