"""The exported sensor Verilog under cocotb on Icarus, with cocotbext-axi's models.

The sensor (:class:`ridgeflow.hdl.sensor.top.SensorTop`, external frame stores) is exported
once per configuration and size into ``$RIDGEFLOW_CACHE_DIR/cocotb/`` (cached: the key covers the
parameters and the sources the Verilog comes from), compiled with cocotb's Icarus
runner, and each cocotb test of ``tests/sim/cocotb/sensor_tb.py`` runs in its own
simulator process (so pytest-xdist spreads them over the cores).  A pytest item
fails when its cocotb test fails (read from the results XML).

The export is the drop-in IP's top: ``aclk`` / ``aresetn`` (active low) and TKEEP on the
output streams (the Verilator harness runs the ``clk`` / ``rst`` export).  The
``driver_sequence`` case runs the C driver of ``sw/`` itself, built with
``gcc -Wall -Wextra -Werror`` against the header PeakRDL generates from the register
map's SystemRDL source.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import resource
import shutil
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from ridgeflow.sim.harness.cache_dir import cache_dir

ROOT = Path(__file__).resolve().parents[3]
TB_DIR = Path(__file__).resolve().parent
BUILD = cache_dir("cocotb")
TOP = "ridgeflow_sensor"

CONFIG = "paper"
# The export's maxima = the driven frame size: the obstacle pipeline is calibrated for
# one frame size (ridgeflow.golden.obstacle.scene.default_camera at that size).
WIDTH, HEIGHT = 32, 24          # driven frame size (frame_size register)
MAX_WIDTH, MAX_HEIGHT = 32, 24  # the export's maxima
DATA_WIDTH = 128               # 0.75 read beats per pixel: the bus keeps up at full rate
VBLANK = 10                     # lines of vertical blanking between frames
TIMESCALE = ("1ns", "1ps")
# The runner compiles with -g2012; a later -g2005 wins.  Needed: in SystemVerilog mode a
# declaration initialiser (`reg t = 0;`, which Yosys uses to run each `always @*` block
# once at time 0) makes no event, so combinational outputs that never change stay X
# (m_axi_wvalid was X from time 0 on).  Amaranth's Verilog is Verilog-2005 anyway.
BUILD_ARGS = ["-g2005"]
RESET = "aresetn"
# The frame stores' base address the bench programs (store_base), where it maps the AxiRam.
STORE_BASE = 0x1000_0000

CASES = ["clean_stream", "short_line", "long_line", "missing_sof", "early_end",
         "disabled_input_dropped", "store_status_clear", "interrupt", "driver_sequence"]

needs_iverilog = pytest.mark.skipif(
    shutil.which("iverilog") is None or shutil.which("vvp") is None,
    reason="Icarus Verilog (iverilog, vvp) is not installed: apt-get install iverilog")


def _key():
    """Cache key: parameters, tool versions and every source the Verilog comes from."""
    import amaranth
    h = hashlib.sha256()
    h.update(repr((CONFIG, MAX_WIDTH, MAX_HEIGHT, DATA_WIDTH, TIMESCALE, BUILD_ARGS, RESET,
                   amaranth.__version__)).encode())
    h.update(subprocess.run(["iverilog", "-V"], capture_output=True, text=True).stdout
             .splitlines()[0].encode())
    from ridgeflow.sim.harness.sensor_run import _export_sources
    for p in _export_sources():                 # with hdl/sensor/registers.rdl
        h.update(p.relative_to(ROOT).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def _memory_bytes():
    from ridgeflow.hdl.sensor.core import sensor_stores
    return sensor_stores(CONFIG, MAX_WIDTH, MAX_HEIGHT, DATA_WIDTH, obstacles=True,
                         elaborate=False).memory_bytes


@pytest.fixture(scope="module")
def sensor_build():
    """(runner, build directory): the exported sensor compiled for Icarus (cached)."""
    from cocotb_tools.runner import get_runner
    from ridgeflow.sim.toolchain.export_sensor import export_sensor
    name = f"sensor_{CONFIG}_{MAX_WIDTH}x{MAX_HEIGHT}_d{DATA_WIDTH}-{_key()}"
    bdir = BUILD / name
    BUILD.mkdir(parents=True, exist_ok=True)
    runner = get_runner("icarus")
    with open(BUILD / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)        # one xdist worker builds, the others wait
        try:
            verilog = bdir / f"{TOP}.v"
            done = bdir / "built"
            if not done.exists():
                shutil.rmtree(bdir, ignore_errors=True)
                export_sensor(TOP, bdir, CONFIG, MAX_WIDTH, MAX_HEIGHT, store="external",
                              data_width=DATA_WIDTH, reset=RESET)
            runner.build(sources=[verilog], hdl_toplevel=TOP, build_dir=bdir,
                         build_args=BUILD_ARGS, timescale=TIMESCALE,
                         always=not done.exists())
            done.touch()
            # Builds of older sources (other keys) of this configuration and size.
            prefix = name.rsplit("-", 1)[0] + "-"
            for old in BUILD.glob(prefix + "*"):
                if old.is_dir() and old != bdir and time.time() - old.stat().st_mtime > 3600:
                    shutil.rmtree(old, ignore_errors=True)
                    (BUILD / f"{old.name}.lock").unlink(missing_ok=True)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return runner, bdir


def _driver_library(out_dir):
    """The C driver (sw/ridgeflow_driver.c) as a shared library, against the generated
    header; None (the case is skipped) without PeakRDL-cheader or gcc."""
    if shutil.which("gcc") is None:
        return None
    from ridgeflow.sim.errors import InputError
    from ridgeflow.sim.toolchain.register_docs import write_register_header
    try:
        header = write_register_header(out_dir / "ridgeflow_regs.h", MAX_WIDTH, MAX_HEIGHT)
    except InputError:              # PeakRDL-cheader (the ip extra) is not installed
        return None
    lib = out_dir / "libridgeflow_driver.so"
    subprocess.run(["gcc", "-std=c11", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC",
                    "-I", str(header.parent), "-I", str(ROOT / "sw"),
                    str(ROOT / "sw" / "ridgeflow_driver.c"), "-o", str(lib)],
                   check=True, capture_output=True, text=True)
    return lib


@contextlib.contextmanager
def _on_path(path):
    sys.path.insert(0, str(path))       # the runner passes sys.path to the simulator
    try:
        yield
    finally:
        sys.path.remove(str(path))


def _results(xml_path):
    """[(test name, failure message or None)] from cocotb's xUnit results."""
    out = []
    for tc in ET.parse(xml_path).getroot().iter("testcase"):
        fail = tc.find("failure")
        if fail is None:
            fail = tc.find("error")
        msg = None if fail is None else (fail.get("message") or fail.text or "failed")
        out.append((tc.get("name"), msg))
    return out


@needs_iverilog
@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_cocotb_sensor(sensor_build, case, tmp_path):
    runner, bdir = sensor_build
    results = tmp_path / "results.xml"
    driver = None
    if case == "driver_sequence":
        driver = _driver_library(tmp_path)
        if driver is None:
            pytest.skip("the C driver needs gcc and peakrdl-cheader (pip install -e \".[ip]\")")
    env = {
        "RIDGEFLOW_CONFIG": CONFIG,
        "RIDGEFLOW_WIDTH": str(WIDTH), "RIDGEFLOW_HEIGHT": str(HEIGHT),
        "RIDGEFLOW_MAX_WIDTH": str(MAX_WIDTH), "RIDGEFLOW_MAX_HEIGHT": str(MAX_HEIGHT),
        "RIDGEFLOW_MEM_BYTES": str(_memory_bytes()), "RIDGEFLOW_STORE_BASE": hex(STORE_BASE),
        "RIDGEFLOW_VBLANK": str(VBLANK), "RIDGEFLOW_SEED": "1", "RIDGEFLOW_RESET": RESET,
    }
    if driver is not None:
        env["RIDGEFLOW_DRIVER_LIB"] = str(driver)
    log = tmp_path / "sim.log"
    t0, cpu0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
    with _on_path(TB_DIR):
        try:
            runner.test(test_module="sensor_tb", hdl_toplevel=TOP, build_dir=bdir,
                        test_dir=tmp_path, testcase=case, results_xml=str(results),
                        extra_env=env, timescale=TIMESCALE, log_file=log)
        except SystemExit:          # the runner exits on failure under pytest; see the XML
            pass
    wall = time.perf_counter() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = cpu1.ru_utime - cpu0.ru_utime + cpu1.ru_stime - cpu0.ru_stime
    tail = log.read_text(errors="replace")[-6000:] if log.exists() else ""
    assert results.exists(), f"no cocotb results (simulator crashed?)\n{tail}"
    res = _results(results)
    assert [n for n, _ in res] == [case], f"cocotb ran {res}\n{tail}"
    failed = [(n, m) for n, m in res if m is not None]
    assert not failed, f"cocotb test {case} failed: {failed[0][1]}\n{tail}"
    print(f"{case}: passed in {wall:.1f} s ({cpu:.1f} s simulator CPU)")
