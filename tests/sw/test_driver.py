"""The C driver (sw/) against the header PeakRDL generates from the SystemRDL source:
built with gcc -Wall -Wextra -Werror, run on a register model (tests/sw/driver_host_test.c),
its register offsets checked against the register map."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from ridgeflow.hdl.sensor.core import REGISTERS

ROOT = Path(__file__).resolve().parents[2]
CFLAGS = ["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic"]

pytest.importorskip("peakrdl_cheader", reason="the ip extra (pip install -e \".[ip]\")")
needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")


@pytest.fixture(scope="module")
def header(tmp_path_factory):
    from ridgeflow.sim.toolchain.register_docs import write_register_header
    return write_register_header(tmp_path_factory.mktemp("sw") / "ridgeflow_regs.h")


def test_the_header_has_every_field(header):
    text = header.read_text()
    for r in REGISTERS:
        for f in r.fields:
            mask = ((1 << f.width) - 1) << f.lsb
            m = re.search(rf"#define RIDGEFLOW__{r.name.upper()}__{f.name.upper()}_bm (0x[0-9a-f]+)",
                          text)
            assert m and int(m.group(1), 16) == mask, (r.name, f.name)
    assert "#define RIDGEFLOW__ID__ID_reset 0x52464c57" in text


@needs_gcc
def test_the_driver_builds_and_runs_on_a_register_model(header, tmp_path):
    exe = tmp_path / "driver_host_test"
    cmd = ["gcc", *CFLAGS, "-I", str(header.parent), "-I", str(ROOT / "sw"),
           str(ROOT / "sw" / "ridgeflow_driver.c"), str(ROOT / "tests" / "sw" / "driver_host_test.c"),
           "-o", str(exe)]
    build = subprocess.run(cmd, capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    assert build.stderr == ""                      # not one warning
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30)
    assert run.returncode == 0 and "driver: ok" in run.stdout, run.stdout
    offsets = dict(re.findall(r"offset (\w+) (\d+)", run.stdout))
    assert {k: int(v) for k, v in offsets.items()} == {r.name: r.addr for r in REGISTERS}


def test_the_flow_word_macros_are_the_flow_layout():
    """The header's flow-word macros read the fields where the flow core puts them."""
    from ridgeflow.golden.flow.config import CONFIGS
    from ridgeflow.hdl.flow.pipeline import flow_layout
    from ridgeflow.sim.payload_codec import fields
    text = (ROOT / "sw" / "ridgeflow_driver.h").read_text()
    got = {}
    for name in ("U", "V", "VALID", "CLAMPED", "CONFIDENCE"):
        m = re.search(rf"#define RIDGEFLOW_FLOW_{name}\(w\) .*?(?:>> (\d+)\) )?& 0x([0-9A-F]+)u",
                      text)
        assert m, name
        got[name.lower()] = (int(m.group(1) or 0), int(m.group(2), 16).bit_length())
    want = {k: (off, width) for k, (off, width, _) in fields(flow_layout(CONFIGS["paper"])).items()}
    assert got == want
