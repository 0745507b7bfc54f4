# amaranth: UnusedElaboratable=no
"""Verilog export, the Verilator backend, and waveform (VCD) capture and comparison.

One small stage top (a vertical [1, 2, 1] / 4 filter with line buffers, a
struct output and an error port) is exported once; its Verilator models (plain
and trace) are built once into the Verilator cache (``$RIDGEFLOW_CACHE_DIR/verilator``) and reused across tests and
runs (the cache is keyed by the Verilog and harness sources).
"""

import argparse
import json
import shutil
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from amaranth.hdl import Module, signed, unsigned
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.stream.fir import FIR1D
from ridgeflow.hdl.stream.pixel import pixel_signature
from ridgeflow.sim.harness import pysim_backend
from ridgeflow.sim.harness import verilator_backend as vb
from ridgeflow.sim.toolchain.export import (LINT_WAIVERS, export_verilog, iverilog_compile, lint, read_meta,
                        verilog_text)
from ridgeflow.sim.harness.pysim_backend import split_frames
from ridgeflow.sim.harness.stall import StallPattern
from ridgeflow.sim.harness.vcd_compare import (compare_vcd, load_sidecar, read_frames, read_transfers,
                             read_vcd_header)
from ridgeflow.sim.harness.backends import run_frames as run_backend
from ridgeflow.sim.harness.cache_dir import cache_dir

ROOT = Path(__file__).resolve().parents[3]
BUILD = cache_dir("verilator")
HAVE_TOOLS = all(shutil.which(t) for t in ("verilator", "iverilog", "g++", "make"))
needs_tools = pytest.mark.skipif(not HAVE_TOOLS, reason="verilator, iverilog, g++ or make missing")

OUT_LAYOUT = data.StructLayout({"f": signed(10), "odd": 1})
SIZES = [(6, 8), (5, 11), (12, 16)]          # (H, W); the last is the elaboration maximum
VBLANK = 2


class SmallStage(wiring.Component):
    """Test stage top: FIR1D([1, 2, 1], shift 2) along y; output {f, odd = f[0]}.

    ``error`` goes high (sticky) when a pixel is accepted with ``width < 2``.
    """

    def __init__(self, max_width=16, max_height=12):
        self.fir = FIR1D([1, 2, 1], unsigned(8), 2, 10, "y", max_width=max_width,
                         max_height=max_height)
        super().__init__({
            "i": In(pixel_signature(unsigned(8))),
            "o": Out(pixel_signature(OUT_LAYOUT)),
            "width": In(range(max_width + 1)),
            "height": In(range(max_height + 1)),
            "error": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        m.submodules.fir = fir = self.fir
        wiring.connect(m, wiring.flipped(self.i), fir.i)
        m.d.comb += [
            fir.width.eq(self.width), fir.height.eq(self.height),
            self.o.valid.eq(fir.o.valid), fir.o.ready.eq(self.o.ready),
            self.o.payload.sof.eq(fir.o.payload.sof), self.o.payload.eol.eq(fir.o.payload.eol),
            self.o.payload.data.f.eq(fir.o.payload.data),
            self.o.payload.data.odd.eq(fir.o.payload.data[0]),
        ]
        with m.If(self.i.valid & self.i.ready & (self.width < 2)):
            m.d.sync += self.error.eq(1)
        return m


def ref_small(frame):
    """Output data words of SmallStage: f | f[0] << 10 (f >= 0 here)."""
    a = np.asarray(frame, dtype=np.int64)
    p = np.pad(a, ((1, 1), (0, 0)), mode="edge")
    f = (p[:-2] + 2 * p[1:-1] + p[2:] + 2) >> 2
    return ((f & 0x3FF) | ((f & 1) << 10)).astype(np.uint64)


def make_frames(seed=1):
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, size, dtype=np.uint64) for size in SIZES]


@pytest.fixture(scope="module")
def verilog(tmp_path_factory):
    # The same text as run_frames(SmallStage(), ..., name="small_stage") exports: one model.
    return export_verilog(SmallStage(), "small_stage", tmp_path_factory.mktemp("v"))[0]


# --- export -----------------------------------------------------------------------------------

def test_export_header_and_ports(verilog):
    text = verilog.read_text()
    ports = vb.verilog_ports(text, "small_stage")
    assert ports == {
        "clk": ("input", 1), "rst": ("input", 1),
        "s_axis_tdata": ("input", 8), "s_axis_tuser": ("input", 1),
        "s_axis_tlast": ("input", 1), "s_axis_tvalid": ("input", 1),
        "s_axis_tready": ("output", 1),
        "m_axis_tdata": ("output", 11), "m_axis_tuser": ("output", 1),
        "m_axis_tlast": ("output", 1), "m_axis_tvalid": ("output", 1),
        "m_axis_tready": ("input", 1),
        "frame_width": ("input", 5), "frame_height": ("input", 4), "error": ("output", 1),
    }
    meta = read_meta(verilog)
    assert meta["m_axis_tdata_fields"] == {"data.f": [0, 10, True], "data.odd": [10, 1, False]}
    assert meta["has_size"] and meta["has_error"] and meta["family"] == "generic"
    assert meta["top_class"] == f"{__name__}.SmallStage"
    assert "//   [9:0] data.f signed(10)" in text
    assert "//   [10:10] data.odd unsigned(1)" in text
    assert "Target family: generic" in text
    info = read_meta(verilog_text(SmallStage(), "s", family="xc7", info={"stage": "der"}))
    assert info["stage"] == "der" and info["family"] == "xc7" and info["name"] == "s"


def test_export_rejects_bad_names_and_families():
    with pytest.raises(ValueError, match="Module name must be a Verilog identifier"):
        verilog_text(SmallStage(), "a__b")
    with pytest.raises(ValueError, match="Family must be one of generic, xc2vp, xc4v, xc7"):
        verilog_text(SmallStage(), "ok", family="ice40")
    with pytest.raises(TypeError, match="pixel stream member 'i'"):
        verilog_text(types.SimpleNamespace(i=None), "ok")


@needs_tools
def test_lint_and_iverilog(verilog):
    assert "-Wno-WIDTH" in LINT_WAIVERS
    assert lint(verilog) == ""
    iverilog_compile(verilog)


# --- the C++ stall pattern --------------------------------------------------------------------

@needs_tools
def test_stall_header_matches_python(tmp_path):
    src = tmp_path / "t.cpp"
    src.write_text(
        '#include <cstdio>\n#include "stall.h"\n'
        "int main() {\n"
        "  const unsigned long long seeds[] = {0, 1, 7, 0xFFFFFFFFFFFFFFFFULL};\n"
        "  for (auto s : seeds) {\n"
        "    ridgeflow::StallPattern p(0.3, 0.7, s);\n"
        "    for (unsigned long long c = 0; c < 300; ++c)\n"
        "      std::printf(\"%d%d\", p.gap(c), p.hold(c));\n"
        "    std::printf(\" %.17g\\n\", ridgeflow::stall_uniform(s, 1, 12345));\n"
        "  }\n}\n")
    exe = tmp_path / "t"
    subprocess.run(["g++", "-O2", "-I", str(vb.HARNESS_DIR), str(src), "-o", str(exe)],
                   check=True)
    lines = subprocess.run([str(exe)], capture_output=True, text=True,
                           check=True).stdout.split("\n")
    from ridgeflow.sim.harness.stall import uniform
    for line, seed in zip(lines, [0, 1, 7, (1 << 64) - 1]):
        p = StallPattern(0.3, 0.7, seed)
        bits, u = line.split()
        assert bits == "".join(f"{int(p.gap(c))}{int(p.hold(c))}" for c in range(300))
        assert float(u) == uniform(seed, 1, 12345)


# --- backends agree ---------------------------------------------------------------------------

@needs_tools
@pytest.mark.parametrize("stall", [0.0, 0.3])
def test_verilator_matches_pysim(verilog, stall):
    frames = make_frames()
    pattern = StallPattern(stall, stall, seed=11)
    v_out, v_stats = vb.run_frames(verilog, frames, pattern, vblank=VBLANK, build_dir=BUILD)
    p_out, p_stats = pysim_backend.run_frames(SmallStage(), frames, pattern, vblank=VBLANK)
    assert [o.shape for o in v_out] == SIZES
    for v, p, f in zip(v_out, p_out, frames):
        np.testing.assert_array_equal(v, p)
        np.testing.assert_array_equal(v, ref_small(f))
    counters = {k: v for k, v in p_stats.items() if k != "wall_seconds"}
    assert {k: v_stats[k] for k in counters} == counters
    assert v_stats["pixels"] == sum(h * w for h, w in SIZES)
    assert (v_stats["gap_cycles"] > 0) == (stall > 0)
    assert v_stats["error_cycles"] == 0
    assert v_stats["sim_cycles_per_s"] > 0 and v_stats["build_seconds"] >= 0


@needs_tools
def test_component_input_and_build_cache(verilog):
    frames = make_frames(seed=2)[:2]
    pattern = StallPattern(0.2, 0.1, seed=3)
    # A component is exported on the fly; same Verilog text -> the same cached model.
    out1, s1 = vb.run_frames(SmallStage(), frames, pattern, vblank=VBLANK, name="small_stage",
                             build_dir=BUILD)
    stamp = Path(s1["model_dir"]) / "model.json"
    mtime = stamp.stat().st_mtime_ns
    out2, s2 = vb.run_frames(SmallStage(), frames, pattern, vblank=VBLANK, name="small_stage",
                             build_dir=BUILD)
    assert s2["build_cached"] and s2["build_seconds"] == 0.0
    assert s2["model_dir"] == s1["model_dir"] and stamp.stat().st_mtime_ns == mtime
    model = vb.build_model(verilog, build_dir=BUILD)
    assert model.cached and str(model.directory) == s1["model_dir"]
    for a, b in zip(out1, out2):
        np.testing.assert_array_equal(a, b)
    assert {k: s1[k] for k in vb.MODEL_COUNTERS} == {k: s2[k] for k in vb.MODEL_COUNTERS}


@needs_tools
def test_frame_size_must_fit_ports(verilog):
    with pytest.raises(ValueError, match="does not fit the frame_width port"):
        vb.run_frames(verilog, [np.zeros((4, 32), dtype=np.uint64)], StallPattern(),
                      build_dir=BUILD)


# --- the testbenches' sources and the runner ----------------------------------------------------

def test_harness_sources_are_hashed_into_the_key(tmp_path, monkeypatch):
    from ridgeflow.sim.harness.sensor_run import SENSOR_HARNESS
    assert vb.STAGE_HARNESS.sources == ("stage_harness.cpp", "harness_core.h", "stall.h")
    assert SENSOR_HARNESS.sources == ("sensor_harness.cpp", "harness_core.h", "axi_memory.h",
                                      "stall.h")
    # Every source is installed with the package.
    import tomllib
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    globs = data["tool"]["setuptools"]["package-data"]["ridgeflow.sim"]
    sim_dir = vb.HARNESS_DIR.parents[1]
    for src in vb.HARNESS_DIR.iterdir():
        rel = src.relative_to(sim_dir)
        assert any(rel.match(g) for g in globs), f"{rel} is not in pyproject's package-data"
    # A change of any source, the shared core among them, changes the key of every model.
    copy = tmp_path / "verilator"
    shutil.copytree(vb.HARNESS_DIR, copy)
    monkeypatch.setattr(vb, "HARNESS_DIR", copy)
    monkeypatch.setattr(vb, "verilator_version", lambda: "Verilator 0.0 (test)")
    harnesses = (vb.STAGE_HARNESS, SENSOR_HARNESS)
    keys = [vb._key("module m; endmodule\n", False, h.sources) for h in harnesses]
    assert keys[0] != keys[1]
    for src in ("harness_core.h", "stall.h"):
        (copy / src).write_text((copy / src).read_text() + "// changed\n")
        new = [vb._key("module m; endmodule\n", False, h.sources) for h in harnesses]
        assert new[0] != keys[0] and new[1] != keys[1], src
        keys = new
    assert vb._key("module m; endmodule\n", False, vb.STAGE_HARNESS.sources, rewrite=False) \
        != keys[0]


FAKE_TESTBENCH = r"""#!{python}
# A stand-in for a built testbench: echoes the frame file as output transfers.
import json, os, sys, time
import numpy as np
args = sys.argv[1:]
opts = dict(zip(args[::2], args[1::2]))
out_dir = os.path.dirname(os.path.abspath(__file__))
with open(os.path.join(out_dir, "argv.json"), "w") as fp:
    json.dump(args, fp)
mode = opts["--mode"]
if mode == "timeout":
    sys.stderr.write("timeout: 1 of 4 output pixels after 99 cycles\n")
    sys.exit(3)
if mode == "axi":
    sys.stderr.write("axi: burst crosses a 4 KB boundary\n")
    sys.exit(4)
if mode == "fail":
    sys.stderr.write("boom\n")
    sys.exit(1)
if mode == "silent":
    sys.exit(0)
raw = np.fromfile(opts["--in"], dtype=np.uint64)
words = raw[3:]
sys.stderr.write("a note\nprogress 1 4\n")
sys.stderr.flush()
# The runner must pass that line on while this process still runs: the callback creates
# the file this waits for.
go = os.path.join(out_dir, "go")
for _ in range(200):
    if os.path.exists(go):
        break
    time.sleep(0.05)
else:
    sys.exit(9)
sys.stderr.write("progress 4 4\n")
flags = np.array([1, 2, 0, 2], dtype=np.uint64)
np.stack([words, flags], axis=1).astype(np.uint64).tofile(opts["--out"])
print("some text")
print(json.dumps({"outputs": 4, "cycles": 9}))
"""


def _fake_model(tmp_path):
    exe = tmp_path / "rf_sim"
    exe.write_text(FAKE_TESTBENCH.replace("{python}", sys.executable))
    exe.chmod(0o755)
    return vb.Model("fake", tmp_path, exe, "key", False, {}, 0.0, True)


def test_run_model_passes_progress_on_while_the_testbench_runs(tmp_path):
    model = _fake_model(tmp_path)
    calls = []

    def progress(done, total):
        calls.append((done, total))
        (tmp_path / "go").touch()

    frame = np.array([[5, 6], [7, 300]], dtype=np.uint64)
    summary, streams = vb.run_model(model, [frame], ["--mode", "ok", "--vblank", "3"],
                                    data_mask=0xFF, progress=progress)
    assert summary == {"outputs": 4, "cycles": 9}
    assert calls == [(1, 4), (4, 4), (4, 4)]        # two lines, then once at the end
    np.testing.assert_array_equal(streams["--out"], [[5, 1], [6, 2], [7, 0], [44, 2]])
    argv = json.loads((tmp_path / "argv.json").read_text())
    opts = dict(zip(argv[::2], argv[1::2]))
    assert opts["--limit"] == str(20 * 4 + 100000) and opts["--progress"] == "1"
    assert opts["--vblank"] == "3" and "--vcd" not in opts


@pytest.mark.parametrize("mode, error, message", [
    ("timeout", TimeoutError, "^1 of 4 output pixels after 99 cycles$"),
    ("axi", vb.ToolError, "^fake broke the AXI4 protocol: burst crosses a 4 KB boundary$"),
    ("fail", vb.ToolError, r"rf_sim failed \(1\):\nboom"),
    ("silent", vb.ToolError, "rf_sim printed no summary"),
])
def test_run_model_exit_status(tmp_path, mode, error, message):
    with pytest.raises(error, match=message):
        vb.run_model(_fake_model(tmp_path), [np.zeros((2, 2), np.uint64)], ["--mode", mode],
                     data_mask=0xFF)


@needs_tools
def test_progress_lines_come_during_the_run(verilog):
    """The testbench reports about every 1 % of the outputs (here every 2 of 295)."""
    calls = []
    out, stats = vb.run_frames(verilog, make_frames(), StallPattern(0.2, 0.2, seed=1),
                               vblank=VBLANK, build_dir=BUILD,
                               progress=lambda k, n: calls.append((k, n)))
    n = sum(h * w for h, w in SIZES)
    assert calls[-1] == (n, n) and {total for _, total in calls} == {n}
    assert [k for k, _ in calls[:-1]] == list(range(2, n + 1, 2))


def test_frames_from_words_matches_split_frames():
    rng = np.random.default_rng(5)
    d = rng.integers(0, 1 << 11, 12, dtype=np.uint64)

    def words(flags):
        return [int(x) | (f & 1) << 11 | (f >> 1) << 12 for x, f in zip(d, flags)]

    good = [1, 0, 2, 0, 0, 2, 1, 2, 0, 2, 0, 2]        # 2x3 frame, then a 3x2 frame
    out = vb.frames_from_words(d, good, 11)
    ref = split_frames(words(good), 0, (1 << 11) - 1, 11, 12)
    assert [o.shape for o in out] == [(2, 3), (3, 2)]
    for a, b in zip(out, ref):
        np.testing.assert_array_equal(a, b)
    for bad, msg in (([0] * 12, "the first output pixel has no sof"),
                     ([1, 0, 2, 0, 2, 0, 0, 0, 0, 0, 0, 2], "output row of 2 pixels"),
                     ([1, 0, 1] + [2] * 9, "output sof in the middle of a row"),
                     ([1] + [0] * 11, "the last output row has no eol")):
        with pytest.raises(ValueError, match=msg):
            vb.frames_from_words(d, bad, 11)
        with pytest.raises(ValueError, match=msg):
            split_frames(words(bad), 0, (1 << 11) - 1, 11, 12)


# --- waveforms --------------------------------------------------------------------------------

def _run_vcd(backend, tmp_path):
    frames = make_frames(seed=4)[:2]
    vcd = tmp_path / f"{backend}.vcd"
    kwargs = {"build_dir": BUILD, "name": "small_stage"} if backend == "verilator" else {}
    out, stats = run_backend(backend, SmallStage(), frames, StallPattern(0.3, 0.3, seed=9),
                             vblank=VBLANK, vcd=vcd, params={"stage": "test", "config": "none"},
                             **kwargs)
    return frames, vcd, out, stats


@needs_tools
@pytest.mark.parametrize("backend", ["pysim", "verilator"])
def test_vcd_round_trip(backend, tmp_path):
    frames, vcd, out, stats = _run_vcd(backend, tmp_path)
    side = load_sidecar(vcd)
    assert side["backend"] == backend and side["stage"] == "test"
    assert side["sizes"] == [[w, h] for h, w in SIZES[:2]] and side["vblank"] == VBLANK
    assert side["stall"] == {"p_in": 0.3, "p_out": 0.3, "seed": 9}
    with open(vcd) as fp:
        names = read_vcd_header(fp)
    assert all(side["signals"][k] in names for k in ("clk", "valid", "ready", "data", "sof", "eol"))
    gtkw = (tmp_path / side["gtkw"]).read_text()
    assert "-output stream" in gtkw and side["signals"]["valid"] in gtkw
    assert side["signals"]["clk"] in gtkw
    words = read_transfers(vcd, side)
    assert len(words) == sum(h * w for h, w in SIZES[:2])
    back = read_frames(vcd)
    assert len(back) == len(out)
    for a, b, f in zip(back, out, frames):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, ref_small(f))
    report = compare_vcd(vcd, [ref_small(f) for f in frames])
    assert report["ok"] and report["mismatches"] == 0 and report["frames"] == 2


def _corrupt_transfer(src, dst, side, k):
    """Flip bit 0 of the data value sampled by transfer ``k``; return the transfers it hits."""
    lines = src.read_text().splitlines(keepends=True)
    with open(src) as fp:
        names = read_vcd_header(fp)
    code = {s: names[side["signals"][s]][0] for s in ("clk", "valid", "ready", "data")}
    start = next(i for i, ln in enumerate(lines) if "$enddefinitions" in ln) + 1
    cur, where, pending, pwhere = {}, {}, {}, {}
    uses, n = {}, [0]

    def high(v):
        return v is not None and "1" in v.lstrip("b")

    def flush():
        if pending.get(code["clk"]) == "1" and cur.get(code["clk"]) == "0" and \
                high(cur.get(code["valid"])) and high(cur.get(code["ready"])):
            uses.setdefault(where[code["data"]], []).append(n[0])
            n[0] += 1
        cur.update(pending)
        where.update(pwhere)
        pending.clear()
        pwhere.clear()

    for idx in range(start, len(lines)):
        tok = lines[idx].split()
        if not tok:
            continue
        if tok[0][0] == "#":
            flush()
        elif tok[0][0] in "01xz":
            pending[tok[0][1:]], pwhere[tok[0][1:]] = tok[0][0], idx
        elif tok[0][0] == "b":
            pending[tok[1]], pwhere[tok[1]] = tok[0], idx
    flush()
    line = next(li for li, ts in uses.items() if k in ts)
    val, ident = lines[line].split()
    lines[line] = f"{val[:-1]}{'1' if val[-1] == '0' else '0'} {ident}\n"
    dst.write_text("".join(lines))
    return uses[line]


@needs_tools
@pytest.mark.parametrize("backend", ["pysim", "verilator"])
def test_corrupted_vcd_is_detected(backend, tmp_path):
    frames, vcd, out, _ = _run_vcd(backend, tmp_path)
    side = load_sidecar(vcd)
    bad = tmp_path / "bad.vcd"
    k = 60                                   # frame 1 (5x11), row 1, column 1
    hit = _corrupt_transfer(vcd, bad, side, k)
    expected = [ref_small(f) for f in frames]
    report = compare_vcd(bad, expected, side, max_listed=50)
    assert not report["ok"]
    assert report["mismatches"] == len(hit)
    widths = [w for _, w in SIZES[:2]]
    h0 = SIZES[0][0]

    def where(t):
        frame = 0 if t < h0 * widths[0] else 1
        t -= frame * h0 * widths[0]
        return frame, t // widths[frame], t % widths[frame]

    got = [(m["frame"], m["row"], m["col"]) for m in report["first_mismatches"]]
    assert got == [where(t) for t in hit]
    for m in report["first_mismatches"]:
        assert m["got"] == m["expected"] ^ 1
    assert report["mismatches_by_frame"][where(k)[0]] >= 1


# --- command line -----------------------------------------------------------------------------

def _parser(module):
    parser = argparse.ArgumentParser(prog="ridgeflow")
    module.add_parser(parser.add_subparsers(dest="command"))
    return parser


@needs_tools
def test_cmd_compare(tmp_path, monkeypatch, capsys):
    from ridgeflow.sim.cli import cmd_compare
    frames, vcd, out, _ = _run_vcd("pysim", tmp_path)
    calls = []

    def expected_frames_from_sidecar(sidecar, input_dir):
        calls.append((sidecar["stage"], Path(input_dir)))
        return [ref_small(f) for f in frames]

    monkeypatch.setitem(sys.modules, "ridgeflow.sim.harness.stage_run", types.SimpleNamespace(
        expected_frames_from_sidecar=expected_frames_from_sidecar))
    args = _parser(cmd_compare).parse_args(["compare", str(vcd), str(tmp_path), "--json"])
    assert args.func(args) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] and report["mismatches"] == 0 and report["frames"] == 2
    assert calls == [("test", tmp_path)]
    bad = tmp_path / "bad.vcd"
    _corrupt_transfer(vcd, bad, load_sidecar(vcd), 10)
    args = _parser(cmd_compare).parse_args(["compare", str(bad), str(tmp_path), "--json",
                                            "--sidecar", str(vcd) + ".json"])
    assert args.func(args) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["mismatches"] >= 1
    assert set(report["first_mismatches"][0]) == {"frame", "row", "col", "got", "expected"}


def test_cmd_export(tmp_path, monkeypatch, capsys):
    from ridgeflow.golden.flow.config import CONFIGS
    from ridgeflow.sim.cli import cmd_export
    from ridgeflow.sim.errors import InputError
    calls = []

    def build_stage(stage, config, max_width, max_height, store="onchip"):
        calls.append((stage, config, max_width, max_height))
        return SmallStage(max_width, max_height)

    monkeypatch.setitem(sys.modules, "ridgeflow.hdl.flow.stage_tops", types.SimpleNamespace(
        build_stage=build_stage))
    args = _parser(cmd_export).parse_args(
        ["export", "--out", str(tmp_path), "--stage", "der", "--width", "16", "--height",
         "12", "--family", "xc4v"])
    assert args.func(args) == 0
    path = tmp_path / "ridgeflow_der.v"
    assert capsys.readouterr().out.split() == [str(path)]
    assert calls == [("der", CONFIGS["paper"], 16, 12)]
    meta = read_meta(path)
    assert meta["family"] == "xc4v" and meta["max_width"] == 16 and meta["config"] == "paper"
    assert "Target family: xc4v" in path.read_text()
    args = _parser(cmd_export).parse_args(["export", "--out", str(tmp_path), "--config", "nope"])
    with pytest.raises(InputError, match="unknown configuration 'nope'"):
        args.func(args)
