"""``ridgeflow package``: the sensor as a drop-in IP directory.

:func:`package` writes into ``out_dir``::

    <name>.v              the Verilog (aclk / aresetn by default, Vivado interface attributes)
    component.xml         IP-XACT IEEE 1685-2014 (:mod:`ridgeflow.sim.toolchain.ipxact`)
    <name>.core           FuseSoC CAPI2 core: lint, sim, synth targets
                          (:mod:`ridgeflow.sim.toolchain.fusesoc_core`)
    tb/<name>_tb.v        the self-checking bench and its golden vectors (tb/*.hex), when
                          ``vectors`` are given
    sw/ridgeflow_regs.h   C header of the registers (PeakRDL-cheader)
    sw/ridgeflow_driver.[ch]  the C driver (copied from the repository's sw/)
    doc/registers/index.html  the register map as HTML (PeakRDL-html)

and then parses ``component.xml`` back (:func:`check_component`): its ports,
interfaces, registers and fields must be the design's own, or
:class:`~ridgeflow.sim.toolchain.export.ToolError` is raised.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from ridgeflow.sim.toolchain.export import ToolError

__all__ = ["package", "check_component", "SW_DIR", "DRIVER_FILES"]

#: The C driver's sources in the repository (not part of an installed wheel).
SW_DIR = Path(__file__).resolve().parents[2] / "sw"
DRIVER_FILES = ("ridgeflow_driver.h", "ridgeflow_driver.c")
VERSION = "0.1.0"


def check_component(path, top, registers) -> list[str]:
    """Differences between a parsed-back ``component.xml`` and the design (a
    SensorTop and its register list); empty when they agree."""
    from ridgeflow.sim.toolchain.ipxact import read_component, top_ports
    comp = read_component(path)
    diffs = []
    want_ports = top_ports(top)
    if comp["ports"] != want_ports:
        diffs.append(f"ports: component {sorted(set(comp['ports']) ^ set(want_ports))} or "
                     f"directions/widths differ")
    for b in top.interfaces():
        got = comp["interfaces"].get(b.name)
        want = {"kind": b.kind, "mode": b.mode, "ports": dict(b.ports),
                "parameters": dict(b.parameters)}
        if got != want:
            diffs.append(f"interface {b.name}: component {got}, design {want}")
    extra = set(comp["interfaces"]) - {b.name for b in top.interfaces()}
    if extra:
        diffs.append(f"interfaces not in the design: {sorted(extra)}")
    kinds = {"rw": "rw", "ro": "ro", "const": "ro", "w1c": "w1c"}
    want_regs = {}
    for r in registers:
        fields = {}
        for f in r.fields:
            reset = (r.reset >> f.lsb) & ((1 << f.width) - 1) if r.access in ("rw", "const") \
                else (0 if r.access == "w1c" else None)
            fields[f.name] = (f.lsb, f.width, kinds[r.access], reset)
        want_regs[r.name] = {"offset": r.addr, "fields": fields}
    if comp["registers"] != want_regs:
        for name in sorted(set(comp["registers"]) | set(want_regs)):
            if comp["registers"].get(name) != want_regs.get(name):
                diffs.append(f"register {name}: component {comp['registers'].get(name)}, "
                             f"design {want_regs.get(name)}")
    return diffs


def package(out_dir, config="paper", max_width=640, max_height=480, data_width=256,
            camera="default", reset="aresetn", name="ridgeflow_sensor", vectors=None,
            progress=print) -> dict:
    """Write the IP directory (see the module docstring); return a summary:
    ``{"files": [paths], "ports", "interfaces", "registers", "parameters",
    "memory_bytes"}`` (``memory_bytes``: the region the frame stores address on
    ``m_axi``, from the ``store_base`` register's address).

    ``vectors``: the golden stream of the test bench
    (:func:`ridgeflow.sim.harness.testbench_vectors.testbench_vectors` at
    ``max_width x max_height``), or None for no bench and no ``sim`` target.
    """
    from amaranth.back import verilog as _verilog  # noqa: F401  (fail early without it)
    from ridgeflow.hdl.sensor.core import sensor_stores
    from ridgeflow.hdl.sensor.top import FLOW_TDATA_BITS, MASK_TDATA_BITS, SensorTop
    from ridgeflow.sim.toolchain.designs import sensor_camera
    from ridgeflow.sim.toolchain.export_sensor import sensor_verilog
    from ridgeflow.sim.toolchain.fusesoc_core import (TB_NAME, core_file, testbench_verilog,
                                                      write_hex_vectors)
    from ridgeflow.sim.toolchain.ipxact import component_xml
    from ridgeflow.sim.toolchain.register_docs import (HEADER_NAME, write_register_header,
                                                       write_register_html)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    camera = sensor_camera(camera, max_width, max_height)
    top = SensorTop(config, max_width, max_height, "external", data_width, camera, reset=reset)
    obstacles = top.sensor.obstacles is not None
    cfg_name = top.sensor.config.name
    progress(f"package: exporting {name} ({cfg_name}, {max_width}x{max_height}, "
             f"{data_width}-bit AXI4, reset {top.reset_port}) ...")
    vpath = out / f"{name}.v"
    vpath.write_text(sensor_verilog(name, config, max_width, max_height, "external",
                                    data_width, camera=camera, reset=reset, top=top))
    files.append(vpath)

    sw = out / "sw"
    files.append(write_register_header(sw / HEADER_NAME, max_width, max_height))
    sw_files = [(f"sw/{HEADER_NAME}", "cSource", True)]
    for f in DRIVER_FILES:
        if (SW_DIR / f).exists():
            shutil.copyfile(SW_DIR / f, sw / f)
            files.append(sw / f)
            sw_files.append((f"sw/{f}", "cSource", f.endswith(".h")))
    files.append(write_register_html(out / "doc" / "registers", max_width, max_height))

    # The memory region the frame stores address on m_axi (from store_base).
    mem = sensor_stores(top.sensor.config, max_width, max_height, data_width,
                        obstacles=obstacles, elaborate=False).memory_bytes
    tb_files, vec_files = [], []
    if vectors is not None:
        regs = top.sensor.registers
        tb = out / "tb"
        vec_files = write_hex_vectors(vectors, tb)
        tb_path = tb / f"{TB_NAME}.v"
        tb_path.write_text(testbench_verilog(
            name, top, regs, max_width, max_height, vectors["frames"], len(vectors["flow"]),
            len(vectors["mask"] or []), mem))
        tb_files = [tb_path]
        files += tb_files + vec_files

    description = (f"ridgeflow optical-flow sensor ({cfg_name}, up to {max_width}x{max_height}"
                   f"{', obstacle mask' if obstacles else ''}, {data_width}-bit AXI4 frame "
                   f"stores)")
    core = out / f"{name}.core"
    core.write_text(core_file(name, VERSION, vpath.name,
                              [p.relative_to(out).as_posix() for p in tb_files],
                              [p.relative_to(out).as_posix() for p in vec_files], description,
                              sim=vectors is not None))
    files.append(core)

    parameters = {"CONFIG": cfg_name, "MAX_WIDTH": max_width, "MAX_HEIGHT": max_height,
                  "DATA_WIDTH": data_width, "FLOW_TDATA_WIDTH": FLOW_TDATA_BITS,
                  "MASK_TDATA_WIDTH": MASK_TDATA_BITS if obstacles else 0,
                  "OBSTACLES": int(obstacles), "RESET": top.reset_port}
    filesets = {"rtl": [(vpath.name, "verilogSource", False)], "sw": sw_files}
    if tb_files:
        filesets["tb"] = [(p.relative_to(out).as_posix(), "verilogSource", False)
                          for p in tb_files]
    comp = out / "component.xml"
    comp.write_text(component_xml(top, name, parameters, filesets, VERSION, description))
    files.append(comp)
    diffs = check_component(comp, top, top.sensor.registers)
    if diffs:
        raise ToolError("component.xml does not parse back to the design:\n  "
                        + "\n  ".join(diffs))
    progress(f"package: component.xml parsed back: {len(top.signature.members)} ports, "
             f"{len(top.interfaces())} interfaces, {len(top.sensor.registers)} registers "
             f"match the design")
    progress(f"package: the frame stores address {mem:,} bytes on m_axi, from store_base")
    return {"files": files, "ports": len(top.signature.members),
            "interfaces": len(top.interfaces()), "registers": len(top.sensor.registers),
            "parameters": parameters, "memory_bytes": mem}
