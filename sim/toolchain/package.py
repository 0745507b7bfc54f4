"""``ridgeflow package``: the sensor as a drop-in IP directory.

:func:`package` writes into ``out_dir``::

    <name>.v              the Verilog (aclk / aresetn by default, Vivado interface attributes)
    component.xml         IP-XACT IEEE 1685-2014 (:mod:`ridgeflow.sim.toolchain.ipxact`)
    <name>.core           FuseSoC CAPI2 core: lint, sim, synth targets
                          (:mod:`ridgeflow.sim.toolchain.fusesoc_core`)
    tb/<name>_tb.v        the self-checking bench and its golden vectors (tb/*.hex), when
                          ``bench_frames`` > 0
    tb/<name>_<W>x<H>.v   the bench's own build of the IP, when the bench's frames are
                          smaller than the core's (same configuration, data width, reset;
                          the camera scaled to the bench's frame)
    sw/ridgeflow_regs.h   C header of the registers (PeakRDL-cheader)
    sw/registers.rdl      the SystemRDL source of the registers (its parameters' defaults
                          set to the core's maxima: the header's source)
    sw/ridgeflow_driver.[ch]  the C driver (copied from the repository's sw/)
    doc/registers/index.html  the register map as HTML (PeakRDL-html)

and then parses ``component.xml`` back (:func:`check_component`): its ports,
interfaces, registers and fields must be the design's own, or
:class:`~ridgeflow.sim.toolchain.export.ToolError` is raised.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from ridgeflow.sim.toolchain.export import ToolError

__all__ = ["package", "check_component", "register_source", "SW_DIR", "DRIVER_FILES",
           "RDL_NAME"]

#: The C driver's sources in the repository (not part of an installed wheel).
SW_DIR = Path(__file__).resolve().parents[2] / "sw"
DRIVER_FILES = ("ridgeflow_driver.h", "ridgeflow_driver.c")
VERSION = "0.1.0"
#: The SystemRDL source's name in the package's ``sw/``.
RDL_NAME = "registers.rdl"


def register_source(max_width, max_height) -> str:
    """The SystemRDL source of the register map (``hdl/sensor/registers.rdl``) with the
    defaults of its parameters ``MAX_WIDTH`` and ``MAX_HEIGHT`` set to these maxima, so
    that PeakRDL run on it gives the package's header."""
    from ridgeflow.hdl.sensor.register_map import RDL_PATH
    text = RDL_PATH.read_text()
    for param, value in (("MAX_WIDTH", max_width), ("MAX_HEIGHT", max_height)):
        text, n = re.subn(rf"(longint unsigned {param} = )\d+", rf"\g<1>{int(value)}", text,
                          count=1)
        if n != 1:
            raise ToolError(f"{RDL_PATH} has no parameter {param} with a default")
    return text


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
            camera="default", reset="aresetn", name="ridgeflow_sensor", bench_frames=0,
            bench_size=None, bench_vectors=None, progress=print) -> dict:
    """Write the IP directory (see the module docstring); return a summary:
    ``{"files": [paths], "bytes", "ports", "interfaces", "registers", "parameters",
    "memory_bytes", "bench"}`` (``bytes``: the size of everything written, the register
    pages' scripts and styles included; ``memory_bytes``: the region the frame stores
    address on ``m_axi``, from the ``store_base`` register's address; ``bench``: None
    without a bench, else ``{"frames", "width", "height", "module", "verilog"}``, the module the
    bench simulates and its file).

    ``bench_frames``: frames of the test bench's golden stream, made by
    ``bench_vectors(config, width, height, camera, frames)`` (the command line passes
    :func:`ridgeflow.sim.harness.testbench_vectors.testbench_vectors`), 0 for no bench
    and no ``sim`` target.  ``bench_size``: ``(width, height)`` of the bench's frames
    (default: the core's); when smaller than the core's, the bench simulates the IP
    generated at that size (the camera of
    :func:`ridgeflow.sim.toolchain.designs.bench_camera`), since the obstacle
    pipeline takes frames of the one size it is calibrated for.
    """
    from amaranth.back import verilog as _verilog  # noqa: F401  (fail early without it)
    from ridgeflow.hdl.sensor.core import sensor_stores
    from ridgeflow.hdl.sensor.top import FLOW_TDATA_BITS, MASK_TDATA_BITS, SensorTop
    from ridgeflow.sim.toolchain.designs import sensor_camera
    from ridgeflow.sim.toolchain.export_sensor import sensor_verilog
    from ridgeflow.sim.toolchain.fusesoc_core import core_file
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
    (sw / RDL_NAME).write_text(register_source(max_width, max_height))
    files.append(sw / RDL_NAME)
    sw_files = [(f"sw/{HEADER_NAME}", "cSource", True), (f"sw/{RDL_NAME}", "unknown", False)]
    for f in DRIVER_FILES:
        if (SW_DIR / f).exists():
            shutil.copyfile(SW_DIR / f, sw / f)
            files.append(sw / f)
            sw_files.append((f"sw/{f}", "cSource", f.endswith(".h")))
    files.append(write_register_html(out / "doc" / "registers", max_width, max_height))

    # The memory region the frame stores address on m_axi (from store_base).
    mem = sensor_stores(top.sensor.config, max_width, max_height, data_width,
                        obstacles=obstacles, elaborate=False).memory_bytes
    tb_files, vec_files, bench = [], [], None
    if bench_frames:
        if bench_vectors is None:
            raise ValueError("a test bench (bench_frames > 0) needs bench_vectors")
        bench = _write_bench(out, name, top, config, camera, max_width, max_height,
                             data_width, reset, bench_frames, bench_size or (max_width,
                                                                             max_height),
                             mem, bench_vectors, progress)
        tb_files, vec_files = bench.pop("tb_files"), bench.pop("vector_files")
        files += tb_files + vec_files

    description = (f"ridgeflow optical-flow sensor ({cfg_name}, up to {max_width}x{max_height}"
                   f"{', obstacle mask' if obstacles else ''}, {data_width}-bit AXI4 frame "
                   f"stores)")
    core = out / f"{name}.core"
    core.write_text(core_file(name, VERSION, vpath.name,
                              [p.relative_to(out).as_posix() for p in tb_files],
                              [p.relative_to(out).as_posix() for p in vec_files], description,
                              sim=bench is not None, bench=bench))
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
    html = [f for f in (out / "doc" / "registers").rglob("*") if f.is_file()]
    return {"files": files, "bytes": sum(f.stat().st_size for f in {*files, *html}),
            "ports": len(top.signature.members),
            "interfaces": len(top.interfaces()), "registers": len(top.sensor.registers),
            "parameters": parameters, "memory_bytes": mem, "bench": bench}


def _write_bench(out, name, top, config, camera, max_width, max_height, data_width, reset,
                 frames, size, mem, bench_vectors, progress) -> dict:
    """The bench (``tb/``): its golden vectors, its Verilog and, for frames smaller than
    the core's, the IP generated at the bench's size; the ``bench`` summary of
    :func:`package` with ``tb_files`` and ``vector_files``."""
    from ridgeflow.hdl.sensor.core import sensor_stores
    from ridgeflow.hdl.sensor.top import SensorTop
    from ridgeflow.sim.toolchain.designs import bench_camera
    from ridgeflow.sim.toolchain.export_sensor import sensor_verilog
    from ridgeflow.sim.toolchain.fusesoc_core import (TB_NAME, testbench_verilog,
                                                      write_hex_vectors)
    bw, bh = size
    if not (1 <= bw <= max_width and 1 <= bh <= max_height):
        raise ValueError(f"the test bench's frames ({bw}x{bh}) must fit the core's "
                         f"{max_width}x{max_height}")
    tb = out / "tb"
    tb.mkdir(parents=True, exist_ok=True)
    tb_files = []
    dut, dut_name, dut_mem, cam = top, name, mem, camera
    if (bw, bh) != (max_width, max_height):
        cam = bench_camera(camera, max_width, max_height, bw, bh)
        dut_name = f"{name}_{bw}x{bh}"
        dut = SensorTop(config, bw, bh, "external", data_width, cam, reset=reset)
        progress(f"package: exporting the bench's {dut_name} (the same IP at {bw}x{bh}) ...")
        dut_path = tb / f"{dut_name}.v"
        dut_path.write_text(sensor_verilog(dut_name, config, bw, bh, "external", data_width,
                                           camera=cam, reset=reset, top=dut))
        tb_files.append(dut_path)
        dut_mem = sensor_stores(dut.sensor.config, bw, bh, data_width,
                                obstacles=cam is not None, elaborate=False).memory_bytes
    progress(f"package: golden stream of {frames} frames of {bw}x{bh} for the test bench ...")
    vectors = bench_vectors(top.sensor.config, bw, bh, cam, frames)
    vec_files = write_hex_vectors(vectors, tb)
    tb_path = tb / f"{TB_NAME}.v"
    tb_path.write_text(testbench_verilog(
        dut_name, dut, dut.sensor.registers, bw, bh, vectors["frames"], len(vectors["flow"]),
        len(vectors["mask"] or []), dut_mem))
    tb_files.append(tb_path)
    return {"frames": frames, "width": bw, "height": bh, "module": dut_name,
            "verilog": (tb_files[0] if dut is not top else out / f"{name}.v").relative_to(
                out).as_posix(),
            "tb_files": tb_files, "vector_files": vec_files}
