"""The sensor behind flat, vendor-style port names, for Verilog export.

:class:`SensorTop` wraps :class:`~ridgeflow.hdl.sensor.core.Sensor` so that the exported
module's ports read as a Xilinx IP's do::

    s_axis_video_{tdata[7:0], tuser, tlast, tvalid, tready}   camera in
    m_axis_flow_{tdata, tuser, tlast, tvalid, tready}          flow out
    m_axi_{awid, awaddr, awlen, ..., rready}                   AXI4 master (frame stores)
    s_axi_ctrl_{awaddr, ..., rready}                           AXI4-Lite registers
    irq                                                        interrupt (level, active high)

    m_axis_mask_{tdata[7:0], tuser, tlast, tvalid, tready}     obstacle mask out

TUSER is the start of frame, TLAST the end of line.  ``m_axis_flow_tdata``
is 40 bits: ``u`` in bits 15:0 and ``v`` in 31:16 (signed, value / 2^8
pixels per frame for ``paper``), ``valid`` in bit 32, ``clamped`` in bit 33
(the range guard: the flow core's raw u or v left the clamp range
[flow_min, flow_max], -8..7 px/frame for the bundled configurations, and was
limited to it; the register ``flow_clamped`` counts these pixels per frame),
``confidence`` in bits 37:34 (unsigned 0..15: a log2 scale of the smallest
eigenvalue of the flow core's structure tensor, one step a factor of two; at
least 1 where ``valid``, 0 where not; ``ridgeflow sparsification`` measures
it), the rest 0.
``m_axis_mask_tdata`` is 8 bits: bit 0 obstacle (0 where not valid), bit 1
valid, the rest 0; the mask ports exist when the sensor has the obstacle
pipeline (``camera``: the obstacle model's
:class:`~ridgeflow.golden.obstacle.model.Camera`, given by the caller; ``None``, the
default, builds the sensor without it).

Clock and reset: ``clk`` and ``rst`` (active high, synchronous), or with
``reset="aresetn"`` ``aclk`` and ``aresetn`` (active low, synchronous: what
AXI IP expects).  Every port of the exported Verilog carries Vivado's
interface attributes (:meth:`SensorTop.port_attributes`: ``X_INTERFACE_INFO``,
and ``X_INTERFACE_PARAMETER`` on one port of each interface: the stream widths
and flags, the AXI protocol and widths, the clock's associated interfaces and
reset, the reset's polarity), so a block design infers the interfaces of
:meth:`SensorTop.interfaces` (the same description ``ridgeflow package`` writes
as IP-XACT bus interfaces).  The exporter
(:func:`ridgeflow.sim.toolchain.export_sensor.sensor_verilog`) writes them on
the port declarations: as Amaranth signal attributes they would not survive,
because Amaranth's backend gives every signal that carries the same value one
merged set of attributes (``m_axi_awlock`` and ``m_axi_arlock`` are both
constant 0; one of them would carry the other's ``X_INTERFACE_INFO``).  The
output streams have ``TKEEP`` (all ones: every byte of every transfer is data)
for a VDMA's or an AXI4-Stream interconnect's input; the AXI4 master has the
signals an interconnect expects (``AxLOCK``, ``AxCACHE``, ``AxPROT``,
``AxQOS``; see :mod:`ridgeflow.hdl.memory.axi4`).
"""

from dataclasses import dataclass, field

from amaranth.hdl import ClockDomain, Module, Shape
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.golden.obstacle.model import Camera
from ridgeflow.hdl.sensor.core import Sensor

__all__ = ["SensorTop", "BusInterface", "FLOW_TDATA_BITS", "MASK_TDATA_BITS", "RESETS"]

FLOW_TDATA_BITS = 40
MASK_TDATA_BITS = 8
#: The clock and reset port names of each ``reset`` option.
RESETS = {"rst": ("clk", "rst"), "aresetn": ("aclk", "aresetn")}


@dataclass(frozen=True)
class BusInterface:
    """One interface of the top, as Vivado and IP-XACT name it.

    ``kind`` is ``"axis"``, ``"aximm"``, ``"clock"``, ``"reset"`` or ``"interrupt"``
    (the ``xilinx.com`` bus definitions of :attr:`vlnv`); ``mode`` ``"master"`` or
    ``"slave"``; ``ports`` maps each physical port to its logical name
    (``TDATA``, ``AWADDR``, ``CLK``, ``RST``); ``parameters`` the interface
    parameters (``X_INTERFACE_PARAMETER``).
    """
    name: str
    kind: str
    mode: str
    ports: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)

    @property
    def vlnv(self):
        """(vendor, library, name, version) of the bus definition."""
        library = "signal" if self.kind in ("clock", "reset", "interrupt") else "interface"
        return ("xilinx.com", library, self.kind, "1.0")

    @property
    def abstraction_vlnv(self):
        """(vendor, library, name, version) of the RTL abstraction definition."""
        vendor, library, name, version = self.vlnv
        return (vendor, library, f"{name}_rtl", version)

    def info(self, port):
        """The ``X_INTERFACE_INFO`` of ``port``."""
        return f"{':'.join(self.vlnv)} {self.name} {self.ports[port]}"

    def parameter(self):
        """The ``X_INTERFACE_PARAMETER`` (on the interface's first port)."""
        return ", ".join([f"XIL_INTERFACENAME {self.name}"]
                         + [f"{k} {v}" for k, v in self.parameters.items()])


def _flat_members(signature, prefix):
    """(port name, member name, In/Out, shape) of a flat interface, as the sensor sees it."""
    return [(f"{prefix}{name}", name, member.flow, member.shape)
            for name, member in signature.members.items()]


class SensorTop(wiring.Component):
    """Flat-named ports around a :class:`Sensor` (same parameters).

    ``reset``: ``"rst"`` (ports ``clk``, ``rst``, active high) or ``"aresetn"``
    (``aclk``, ``aresetn``, active low); both synchronous.
    """

    def __init__(self, config="paper", max_width=640, max_height=480, store="external",
                 data_width=256, camera=None, obstacle_params=None, reset="rst"):
        if reset not in RESETS:
            raise ValueError(f"reset must be 'rst' or 'aresetn', not {reset!r}")
        self.reset = reset
        self.clock_port, self.reset_port = RESETS[reset]
        if camera is not None and not isinstance(camera, Camera):
            raise TypeError(f"camera must be an obstacle-model Camera or None, not "
                            f"{camera!r} (ridgeflow.sim.toolchain.designs.sensor_camera "
                            f"resolves 'default' and camera.json files)")
        self.sensor = Sensor(config, max_width, max_height, store, data_width, camera,
                             obstacle_params)
        s = self.sensor
        members = {
            self.clock_port: In(1), self.reset_port: In(1),
            "s_axis_video_tdata": In(8), "s_axis_video_tuser": In(1),
            "s_axis_video_tlast": In(1), "s_axis_video_tvalid": In(1),
            "s_axis_video_tready": Out(1),
            "m_axis_flow_tdata": Out(FLOW_TDATA_BITS), "m_axis_flow_tuser": Out(1),
            "m_axis_flow_tlast": Out(1), "m_axis_flow_tvalid": Out(1),
            "m_axis_flow_tready": In(1), "m_axis_flow_tkeep": Out(FLOW_TDATA_BITS // 8),
        }
        if s.obstacles is not None:
            members.update({
                "m_axis_mask_tdata": Out(MASK_TDATA_BITS), "m_axis_mask_tuser": Out(1),
                "m_axis_mask_tlast": Out(1), "m_axis_mask_tvalid": Out(1),
                "m_axis_mask_tready": In(1), "m_axis_mask_tkeep": Out(MASK_TDATA_BITS // 8),
            })
        self._buses = []
        for attr, prefix in (("ctrl", "s_axi_ctrl_"), ("axi", "m_axi_")):
            if hasattr(s, attr):
                flat = _flat_members(getattr(s, attr).signature, prefix)
                for port, _, d, shape in flat:
                    members[port] = d(shape)
                self._buses.append((attr, flat))
        members["irq"] = Out(1)
        super().__init__(members)

    def port_list(self):
        return [getattr(self, n) for n in self.signature.members]

    def port_attributes(self) -> dict[str, dict[str, str]]:
        """Vivado's attributes of every port, ``{port: {name: value}}``:
        ``X_INTERFACE_INFO`` (:meth:`BusInterface.info`) and, on the first port of
        an interface with parameters, ``X_INTERFACE_PARAMETER``."""
        out = {}
        for bus in self.interfaces():
            for i, port in enumerate(bus.ports):
                out[port] = {"X_INTERFACE_INFO": bus.info(port)}
                if i == 0 and bus.parameters:
                    out[port]["X_INTERFACE_PARAMETER"] = bus.parameter()
        return out

    def interfaces(self) -> list[BusInterface]:
        """The interfaces of the ports (every port belongs to one), in port order."""
        names = list(self.signature.members)

        def ports(prefix):
            return {n: n[len(prefix):].upper() for n in names if n.startswith(prefix)}

        def axis(name, mode, nbytes):
            return BusInterface(name, "axis", mode, ports(name + "_"), {
                "TDATA_NUM_BYTES": nbytes, "TUSER_WIDTH": 1, "TDEST_WIDTH": 0,
                "TID_WIDTH": 0, "HAS_TREADY": 1, "HAS_TSTRB": 0,
                "HAS_TKEEP": int(f"{name}_tkeep" in names), "HAS_TLAST": 1})

        streams = [axis("s_axis_video", "slave", 1),
                   axis("m_axis_flow", "master", FLOW_TDATA_BITS // 8)]
        if self.sensor.obstacles is not None:
            streams.append(axis("m_axis_mask", "master", MASK_TDATA_BITS // 8))
        mm = []
        for attr, flat in self._buses:
            sig = getattr(self.sensor, attr).signature
            if attr == "ctrl":
                mm.append(BusInterface("s_axi_ctrl", "aximm", "slave", ports("s_axi_ctrl_"), {
                    "PROTOCOL": "AXI4LITE", "DATA_WIDTH": sig.data_width,
                    "ADDR_WIDTH": sig.addr_width, "READ_WRITE_MODE": "READ_WRITE",
                    "HAS_PROT": 1, "HAS_WSTRB": 1, "HAS_BRESP": 1, "HAS_RRESP": 1}))
            else:
                m = {n: Shape.cast(v.shape) for n, v in sig.members.items()}
                mm.append(BusInterface("m_axi", "aximm", "master", ports("m_axi_"), {
                    "PROTOCOL": "AXI4", "DATA_WIDTH": m["wdata"].width,
                    "ADDR_WIDTH": m["awaddr"].width, "ID_WIDTH": m["awid"].width,
                    "READ_WRITE_MODE": "READ_WRITE", "HAS_BURST": 1, "HAS_LOCK": 1,
                    "HAS_CACHE": 1, "HAS_PROT": 1, "HAS_QOS": 1, "HAS_REGION": 0,
                    "HAS_WSTRB": 1, "HAS_BRESP": 1, "HAS_RRESP": 1,
                    "SUPPORTS_NARROW_BURST": 0, "AWUSER_WIDTH": 0, "ARUSER_WIDTH": 0,
                    "WUSER_WIDTH": 0, "RUSER_WIDTH": 0, "BUSER_WIDTH": 0}))
        busifs = streams + mm
        clock = BusInterface(self.clock_port, "clock", "slave", {self.clock_port: "CLK"}, {
            "ASSOCIATED_BUSIF": ":".join(b.name for b in busifs),
            "ASSOCIATED_RESET": self.reset_port})
        reset = BusInterface(self.reset_port, "reset", "slave", {self.reset_port: "RST"}, {
            "POLARITY": "ACTIVE_LOW" if self.reset == "aresetn" else "ACTIVE_HIGH"})
        irq = BusInterface("irq", "interrupt", "master", {"irq": "INTERRUPT"},
                           {"SENSITIVITY": "LEVEL_HIGH"})
        return [clock, reset] + busifs + [irq]

    def elaborate(self, platform):
        m = Module()
        s = self.sensor
        # The sensor's sync domain, on the top's own clock and reset ports.  The clock
        # port is the domain's clock signal itself: through an assignment (`assign clk =
        # aclk;`) a simulator would see the flops' clock a delta cycle after the
        # port's, and a test bench that drives inputs at the port's edge would race.
        m.domains.sync = cd = ClockDomain("sync", local=True)
        cd.clk = getattr(self, self.clock_port)
        rst = getattr(self, self.reset_port)
        if self.reset == "aresetn":
            m.d.comb += cd.rst.eq(~rst)
        else:
            cd.rst = rst
        m.submodules.sensor = s
        m.d.comb += [
            s.video.payload.data.eq(self.s_axis_video_tdata),
            s.video.payload.sof.eq(self.s_axis_video_tuser),
            s.video.payload.eol.eq(self.s_axis_video_tlast),
            s.video.valid.eq(self.s_axis_video_tvalid),
            self.s_axis_video_tready.eq(s.video.ready),
            self.m_axis_flow_tdata.eq(s.flow.payload.data.as_value()),
            self.m_axis_flow_tuser.eq(s.flow.payload.sof),
            self.m_axis_flow_tlast.eq(s.flow.payload.eol),
            self.m_axis_flow_tvalid.eq(s.flow.valid),
            s.flow.ready.eq(self.m_axis_flow_tready),
            self.m_axis_flow_tkeep.eq(-1),
            self.irq.eq(s.irq),
        ]
        if s.obstacles is not None:
            d = s.mask.payload.data
            m.d.comb += [
                self.m_axis_mask_tdata.eq(d.obstacle | (d.valid << 1)),
                self.m_axis_mask_tuser.eq(s.mask.payload.sof),
                self.m_axis_mask_tlast.eq(s.mask.payload.eol),
                self.m_axis_mask_tvalid.eq(s.mask.valid),
                s.mask.ready.eq(self.m_axis_mask_tready),
                self.m_axis_mask_tkeep.eq(-1),
            ]
        for attr, flat in self._buses:
            bus = getattr(s, attr)
            for port, name, d, _ in flat:
                inner, outer = getattr(bus, name), getattr(self, port)
                if d == In:
                    m.d.comb += inner.eq(outer)
                else:
                    m.d.comb += outer.eq(inner)
        return m
