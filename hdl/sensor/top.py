"""The sensor behind flat, vendor-style port names, for Verilog export.

:class:`SensorTop` wraps :class:`~ridgeflow.hdl.sensor.core.Sensor` so that the exported
module's ports read as a Xilinx IP's do::

    s_axis_video_{tdata[7:0], tuser, tlast, tvalid, tready}   camera in
    m_axis_flow_{tdata, tuser, tlast, tvalid, tready}          flow out
    m_axi_{awid, awaddr, awlen, ..., rready}                   AXI4 master (frame stores)
    s_axi_ctrl_{awaddr, ..., rready}                           AXI4-Lite registers

    m_axis_mask_{tdata[7:0], tuser, tlast, tvalid, tready}     obstacle mask out

TUSER is the start of frame, TLAST the end of line.  ``m_axis_flow_tdata``
is 40 bits: ``u`` in bits 15:0 and ``v`` in 31:16 (signed, value / 2^8
pixels per frame for ``paper``), ``valid`` in bit 32, the rest 0.
``m_axis_mask_tdata`` is 8 bits: bit 0 obstacle (0 where not valid), bit 1
valid, the rest 0; the mask ports exist when the sensor has the obstacle
pipeline (``camera``: ``"default"`` is :func:`default_camera` for the frame
size, ``None`` none).
"""

from amaranth.hdl import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.sensor.core import Sensor

__all__ = ["SensorTop", "FLOW_TDATA_BITS", "MASK_TDATA_BITS", "default_camera"]

FLOW_TDATA_BITS = 40
MASK_TDATA_BITS = 8


def default_camera(width, height):
    """The camera of the ready-made ground-vehicle scenes (:mod:`ridgeflow.golden.obstacle.scene`,
    ``straight``) at this frame size: what exports and synthesis use unless
    given a ``camera.json``."""
    from ridgeflow.golden.obstacle.model import Camera
    from ridgeflow.golden.obstacle.scene import camera_info, scene_params
    return Camera.from_dict(camera_info(scene_params("straight", width=width, height=height)))


def _flat_members(signature, prefix):
    """(port name, member name, In/Out, shape) of a flat interface, as the sensor sees it."""
    return [(f"{prefix}{name}", name, member.flow, member.shape)
            for name, member in signature.members.items()]


class SensorTop(wiring.Component):
    """Flat-named ports around a :class:`Sensor` (same parameters)."""

    def __init__(self, config="paper", max_width=640, max_height=480, store="external",
                 data_width=256, camera="default", obstacle_params=None):
        if isinstance(camera, str) and camera == "default":
            camera = default_camera(max_width, max_height)
        self.sensor = Sensor(config, max_width, max_height, store, data_width, camera,
                             obstacle_params)
        s = self.sensor
        members = {
            "s_axis_video_tdata": In(8), "s_axis_video_tuser": In(1),
            "s_axis_video_tlast": In(1), "s_axis_video_tvalid": In(1),
            "s_axis_video_tready": Out(1),
            "m_axis_flow_tdata": Out(FLOW_TDATA_BITS), "m_axis_flow_tuser": Out(1),
            "m_axis_flow_tlast": Out(1), "m_axis_flow_tvalid": Out(1),
            "m_axis_flow_tready": In(1),
        }
        if s.obstacles is not None:
            members.update({
                "m_axis_mask_tdata": Out(MASK_TDATA_BITS), "m_axis_mask_tuser": Out(1),
                "m_axis_mask_tlast": Out(1), "m_axis_mask_tvalid": Out(1),
                "m_axis_mask_tready": In(1),
            })
        self._buses = []
        for attr, prefix in (("ctrl", "s_axi_ctrl_"), ("axi", "m_axi_")):
            if hasattr(s, attr):
                flat = _flat_members(getattr(s, attr).signature, prefix)
                for port, _, d, shape in flat:
                    members[port] = d(shape)
                self._buses.append((attr, flat))
        super().__init__(members)

    def port_list(self):
        return [getattr(self, n) for n in self.signature.members]

    def elaborate(self, platform):
        m = Module()
        s = self.sensor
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
        ]
        if s.obstacles is not None:
            d = s.mask.payload.data
            m.d.comb += [
                self.m_axis_mask_tdata.eq(d.obstacle | (d.valid << 1)),
                self.m_axis_mask_tuser.eq(s.mask.payload.sof),
                self.m_axis_mask_tlast.eq(s.mask.payload.eol),
                self.m_axis_mask_tvalid.eq(s.mask.valid),
                s.mask.ready.eq(self.m_axis_mask_tready),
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
