"""Vendor build plans for the sensor: an ISE project (Virtex-II Pro, Virtex-4) or a
Vivado one (7-series), written with Amaranth's Xilinx platform.

The sensor is an IP core, not a board design: its AXI ports are the module's
ports, not pins.  :class:`CorePlatform` is a pinless
:class:`~amaranth.vendor.XilinxPlatform` that keeps the core's ports as the
top module's ports and constrains its clock, so the plan's script runs the
vendor's synthesis (XST with ``-iobuf NO``, or Vivado ``synth_design -mode
out_of_context``) and the implementation steps a user adds in their own top.
The vendor tools themselves are not run here.
"""

from __future__ import annotations

from pathlib import Path

from amaranth.hdl import Elaboratable, Fragment, Module
from amaranth.vendor import XilinxPlatform

__all__ = ["CorePlatform", "DEVICES", "write_build_plan"]

#: device -> (package, speed grade) used for the plan (the user may change them).
DEVICES = {
    "xc4vfx60": ("ff1152", "10"),
    "xc2vp30": ("ff896", "7"),
    "xc7a100t": ("csg324", "1"),
}


class CorePlatform(XilinxPlatform):
    """A Xilinx platform without pins, for synthesising a core with its own ports.

    Use :meth:`for_device` to get the platform class of a part.
    """

    resources = []
    connectors = []
    clock_hz = 100e6

    @classmethod
    def for_device(cls, device, package, speed, clock_hz=100e6):
        return type(f"CorePlatform_{device}", (cls,),
                    {"device": device, "package": package, "speed": speed,
                     "clock_hz": clock_hz})

    def __init__(self, toolchain=None):
        super().__init__(toolchain=toolchain)
        self._core_ports = []

    def prepare(self, elaboratable, name="top", **kwargs):
        assert not self._prepared
        self._prepared = True
        fragment = Fragment.get(elaboratable, self)
        self._design = fragment.prepare(ports=self._core_ports, hierarchy=(name,))
        return self.toolchain_prepare(self._design, name, **kwargs)

    def iter_port_constraints_bits(self):
        return iter(())


class _ClockedCore(Elaboratable):
    """The core as the top, its ports (its own ``clk`` and ``rst`` among them) kept."""

    def __init__(self, core):
        self.core = core

    def elaborate(self, platform):
        m = Module()
        platform._core_ports = self.core.port_list()
        m.submodules.core = self.core
        return m


def write_build_plan(device, out_dir, config="paper", max_width=640, max_height=480,
                     data_width=256, clock_hz=100e6, name="ridgeflow_sensor") -> list[Path]:
    """Write the build plan's files under ``out_dir``; return them."""
    from ridgeflow.hdl.sensor.top import SensorTop
    if device not in DEVICES:
        raise ValueError(f"unknown device {device!r} (known: {', '.join(DEVICES)})")
    package, speed = DEVICES[device]
    platform = CorePlatform.for_device(device, package, speed, clock_hz)()
    period = 1e9 / clock_hz
    if platform.toolchain == "ISE":
        # XST run option (after "run"): keep the ports as netlist ports, no I/O buffers.
        overrides = {"script_after_run": "-iobuf NO",
                     "add_constraints": f'NET "clk" TNM_NET = "clk";\n'
                                        f'TIMESPEC "TS_clk" = PERIOD "clk" {period:g} ns HIGH 50%;'}
    else:
        overrides = {"synth_design_opts": "-mode out_of_context",
                     "add_constraints": f"create_clock -name clk -period {period:g} "
                                        f"[get_ports clk]"}
    top = _ClockedCore(SensorTop(config, max_width, max_height, "external", data_width))
    plan = platform.build(top, name=name, do_build=False, **overrides)
    out_dir = Path(out_dir)
    plan.extract(out_dir)
    return sorted(p for p in out_dir.iterdir() if p.is_file())
