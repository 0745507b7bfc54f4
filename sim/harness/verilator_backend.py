"""Run a stage top as Verilator-compiled Verilog, cycle by cycle, as real video would.

The same timing model, decisions and statistics as :mod:`ridgeflow.sim.harness.pysim_backend`
(see its docstring), implemented by the generic C++ testbench
``sim/harness/verilator/stage_harness.cpp`` on the Verilog that :mod:`ridgeflow.sim.toolchain.export` writes:
for the same frames, ``vblank`` and stall pattern the two backends give the
same output frames and the same :data:`MODEL_COUNTERS` (``cycles``,
``pixels``, ``first_in``, ``last_in``, ``first_out``, ``blank_cycles``,
``input_stall_cycles``, ``gap_cycles``).  Before cycle 0 the harness holds
``rst`` for ``reset_cycles`` cycles, which returns every register to its
initial value, the state Amaranth's simulator starts in (it asserts no
reset); those cycles are not counted.  At most 64 bits of data per pixel.

Models are cached in ``build_dir`` (default
:func:`~ridgeflow.sim.harness.cache_dir.cache_dir` ``("verilator")``:
``$RIDGEFLOW_CACHE_DIR/verilator``, else ``build/verilator``): one directory per design, keyed by a hash
of the Verilog text, the harness sources, the Verilator version, the build
flags and the trace flag; a file lock makes parallel test workers build each
model once.  Verilator's runtime library (``verilated*.o``, most of a small
design's build time) is compiled once per flag set and reused
(``build_dir/runtime-*``).  The frame size is a run-time input, so one build
serves every frame size up to the design's elaboration maxima.  Speed: the
model is built from :func:`ridgeflow.sim.harness.verilator_source.verilator_source`
(the exported Verilog with each register's next-value logic in its clocked block, so
that Verilator evaluates the design once a cycle, not twice), and the generated model
is patched so that the rising-edge ``eval()`` skips Verilator's input-combinational
pass, redundant there (:func:`ridgeflow.sim.harness.verilator_source.patch_ico`).

The C++ testbench is a :class:`Harness` (:data:`STAGE_HARNESS`, ``stage_harness.cpp``,
by default): :mod:`ridgeflow.sim.harness.sensor_run` builds the whole sensor with its own
(``sensor_harness.cpp``, with the C++ AXI4 memory ``axi_memory.h``) through the
same :func:`build_model` and cache.  Both testbenches are built on one core,
``harness_core.h`` (command line, frame files, the timing model's source and sink,
output recording, progress lines, timeout, JSON summary), and both run through one
function, :func:`run_model` (the subprocess, its progress lines, its exit status and
its summary).

Extra statistics: ``sim_seconds`` / ``sim_cycles_per_s`` (the cycle loop,
timed inside the C++ harness, wall clock), ``sim_cpu_seconds`` (its CPU
time: the steadier figure on a shared machine), ``build_seconds`` (time this
call spent building the model: 0 when it was cached), ``build_cached``,
``reset_cycles``, ``error_cycles`` (cycles with ``error`` high, when the top
has an ``error`` port), ``model_dir``.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ridgeflow.sim.toolchain.export import LINT_WAIVERS, ToolError, verilog_text
from ridgeflow.sim.harness.cache_dir import cache_dir
from ridgeflow.sim.harness.pysim_backend import split_frames
from ridgeflow.sim.harness.verilator_source import SOURCE_VERSION, patch_ico, verilator_source

__all__ = ["Model", "Harness", "STAGE_HARNESS", "HARNESS_DIR", "build_model", "run_model",
           "run_frames", "frames_from_words", "harness_sources", "require_ports",
           "require_data_width", "verilator_version",
           "verilog_ports", "bench_cycles_per_s", "MODEL_COUNTERS"]

HARNESS_DIR = Path(__file__).resolve().parent / "verilator"

#: The statistics both backends compute identically.
MODEL_COUNTERS = ("cycles", "pixels", "first_in", "last_in", "first_out", "blank_cycles",
                  "input_stall_cycles", "gap_cycles")

#: Verilator flags of every model build (part of the cache key); then ``make`` with
#: :data:`MAKE_FLAGS` (what ``verilator --build -j 2`` runs, split in two so that
#: the cached runtime objects can be put in place between the steps).  The model
#: and the harness are compiled with -O2; Verilator's runtime library, off the hot
#: path, with -O1 (a third of the -O2 compile time).  ``--x-initial 0``: variables
#: without an initial value (memories whose all-zero ``initial`` block
#: :func:`verilator_source` removed, read-port registers) start at 0, as in
#: Amaranth's simulator.  (Measured and left out: -O3 for the model, no faster;
#: -Os/-O1, 6 % more instructions and slower; ``-fno-dfg``, 1 % fewer instructions.)
BUILD_FLAGS = ("--cc", "--exe", "-O3", "--x-assign", "fast", "--x-initial", "0",
               "-Wno-fatal", *LINT_WAIVERS)
MAKE_FLAGS = ("-j", "2", "OPT_FAST=-O2", "OPT_GLOBAL=-O1", "OPT_SLOW=-O1")
_FORMAT = 3          # bump when the model directory layout changes
_MASK64 = (1 << 64) - 1


@functools.lru_cache(maxsize=None)
def verilator_version() -> str:
    """``verilator --version`` (raises :class:`ToolError` if Verilator is missing)."""
    if shutil.which("verilator") is None:
        raise ToolError("verilator is not installed (apt-get install verilator)")
    return subprocess.run(["verilator", "--version"], capture_output=True, text=True,
                          check=True).stdout.strip()


def verilog_ports(text, module) -> dict:
    """``{port: (direction, width)}`` of ``module`` in Verilog ``text`` (Yosys' style)."""
    m = re.search(rf"^module\s+\\?{re.escape(module)}\s*\((.*?)^endmodule", text, re.M | re.S)
    if m is None:
        raise ValueError(f"no module {module!r} in the Verilog")
    ports = {}
    for d, hi, lo, name in re.findall(
            r"^\s*(input|output)\s+(?:wire\s+|reg\s+)?(?:signed\s+)?(?:\[(\d+):(\d+)\]\s*)?"
            r"\\?([\w$]+)\s*;", m.group(1), re.M):
        ports[name] = (d, int(hi) - int(lo) + 1 if hi else 1)
    return ports


@dataclass
class Model:
    """A built (or cached) Verilator model of one exported top."""
    name: str
    directory: Path
    exe: Path
    key: str
    trace: bool
    ports: dict
    build_seconds: float   #: how long the build took when it was made
    cached: bool           #: True when this call found it built

    @property
    def has_size(self):
        return "frame_width" in self.ports and "frame_height" in self.ports

    @property
    def has_error(self):
        return "error" in self.ports


_INCLUDE = re.compile(r'^[ \t]*#[ \t]*include[ \t]+"([^"]+)"', re.M)


def harness_sources(main, directory=None) -> tuple:
    """``main`` and every file of ``directory`` (default :data:`HARNESS_DIR`) it includes
    (``#include "..."``, at any depth), in the order they are first included: the
    testbench's sources.

    Includes of files that are not in ``directory`` (Verilator's headers, the generated
    ``rf_config.h``) are not followed.
    """
    directory = Path(HARNESS_DIR if directory is None else directory)
    seen, todo = [], [main]
    while todo:
        src = todo.pop(0)
        path = directory / src
        if src in seen or not path.is_file():
            continue
        seen.append(src)
        todo += _INCLUDE.findall(path.read_text())
    return tuple(seen)


def _key(text, trace, sources, rewrite=True):
    """The cache key of a model: the build's versions and flags, every testbench source
    (name and contents) and the Verilog ``text`` it is built from."""
    h = hashlib.sha256()
    h.update(f"ridgeflow-verilator-model {_FORMAT} {SOURCE_VERSION}\n".encode())
    h.update(verilator_version().encode())
    h.update(repr((BUILD_FLAGS, MAKE_FLAGS, bool(trace), bool(rewrite))).encode())
    for src in sources:
        h.update(src.encode() + b"\0" + (HARNESS_DIR / src).read_bytes() + b"\0")
    h.update(text.encode())
    return h.hexdigest()


@functools.lru_cache(maxsize=None)
def _cxx_version():
    cxx = os.environ.get("CXX", "g++")
    try:
        return subprocess.run([cxx, "--version"], capture_output=True, text=True).stdout
    except OSError:
        return cxx


def _runtime_dir(build_dir, trace):
    """Where the compiled Verilator runtime (verilated*.o) of these flags is kept."""
    h = hashlib.sha256(repr((verilator_version(), _cxx_version(), BUILD_FLAGS, MAKE_FLAGS, bool(trace),
                             os.environ.get("CXX"), os.environ.get("CXXFLAGS")))
                       .encode()).hexdigest()[:16]
    return Path(build_dir) / f"runtime-{h}"


def _save_runtime(runtime, obj_dir):
    if runtime.exists():
        return
    tmp = runtime.with_name(f"{runtime.name}.{os.getpid()}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for obj in obj_dir.glob("verilated*.[od]"):
        shutil.copyfile(obj, tmp / obj.name)
    try:
        tmp.rename(runtime)
    except OSError:           # another worker saved it first
        shutil.rmtree(tmp, ignore_errors=True)


def require_ports(ports, need, name, export_hint):
    """Raise :class:`ValueError` unless ``ports`` (``{port: (direction, width)}`` of module
    ``name``) has every port of ``need`` (``{port: direction}``); the message names the
    first one missing and how to export a top that has it (``export_hint``)."""
    for port, d in need.items():
        if port not in ports or ports[port][0] != d:
            raise ValueError(f"module {name} has no {d} port {port} (export it with "
                             f"{export_hint})")


def require_data_width(ports, stream_ports, name, harness="Verilator harness"):
    """Raise :class:`ValueError` when a ``*_tdata`` port of ``stream_ports`` is wider than
    the 64 bits a testbench moves per transfer."""
    for port in stream_ports:
        if ports[port][1] > 64:
            raise ValueError(f"{port} of {name} is {ports[port][1]} bits wide; the {harness} "
                             f"moves at most 64 bits of data per pixel")


def _check_ports(ports, name):
    require_ports(ports, {
        "clk": "input", "rst": "input", "s_axis_tdata": "input", "s_axis_tuser": "input",
        "s_axis_tlast": "input", "s_axis_tvalid": "input", "s_axis_tready": "output",
        "m_axis_tdata": "output", "m_axis_tuser": "output", "m_axis_tlast": "output",
        "m_axis_tvalid": "output", "m_axis_tready": "input"},
        name, "ridgeflow.sim.toolchain.export.export_verilog")
    require_data_width(ports, ("s_axis_tdata", "m_axis_tdata"), name)


def _stage_defines(ports):
    return {"RF_HAS_SIZE": int("frame_width" in ports and "frame_height" in ports),
            "RF_HAS_ERROR": int("error" in ports)}


@dataclass(frozen=True)
class Harness:
    """A C++ testbench (in :data:`HARNESS_DIR`) that :func:`build_model` compiles with a model.

    Attributes
    ----------
    main : str
        The source file compiled with the model (it includes ``rf_config.h``).
    check_ports : callable
        ``check_ports(ports, name)`` raises :class:`ValueError` when the top's ports
        (``{port: (direction, width)}``) do not fit the testbench.
    defines : callable
        ``defines(ports)`` gives the ``{macro: value}`` that ``rf_config.h`` defines
        besides ``RfTop`` and ``RF_SKIP_ICO``.

    Every file of the testbench (:attr:`sources`) is hashed into the model's cache key.
    """
    main: str
    check_ports: Callable
    defines: Callable

    @property
    def sources(self) -> tuple:
        """``main`` and the files of :data:`HARNESS_DIR` it includes (:func:`harness_sources`)."""
        return harness_sources(self.main)


#: The generic stage testbench (``stage_harness.cpp``) of :func:`run_frames`.
STAGE_HARNESS = Harness("stage_harness.cpp", _check_ports, _stage_defines)


def build_model(verilog, name=None, build_dir=None, trace=False,
                harness=STAGE_HARNESS, rewrite=True) -> Model:
    """Verilate and compile the exported top in file ``verilog`` with ``harness``
    (a :class:`Harness`, by default the stage testbench; cached, see module doc).

    ``rewrite=False`` builds the exported Verilog as it is, without
    :func:`~ridgeflow.sim.harness.verilator_source.verilator_source` and without
    :func:`~ridgeflow.sim.harness.verilator_source.patch_ico` (slower to build and to run;
    the same outputs: tests compare the two).
    """
    verilog = Path(verilog)
    text = verilog.read_text()
    if name is None:
        m = re.search(r"^// ridgeflow-meta: .*\"name\": \"(\w+)\"", text, re.M)
        name = m.group(1) if m else verilog.stem
    ports = verilog_ports(text, name)
    harness.check_ports(ports, name)
    vtext = verilator_source(text) if rewrite else text
    key = _key(vtext, trace, harness.sources, rewrite)
    build_dir = _build_dir(build_dir)
    build_dir.mkdir(parents=True, exist_ok=True)
    tag = f"{name}-{key[:16]}" + ("-trace" if trace else "") + ("" if rewrite else "-plain")
    mdir = build_dir / tag
    stamp = mdir / "model.json"
    exe = mdir / "obj" / "rf_sim"

    def existing():
        if stamp.exists() and exe.exists():
            info = json.loads(stamp.read_text())
            if info.get("key") == key:
                return Model(name, mdir, exe, key, trace, ports, info["build_seconds"], True)
        return None

    model = existing()
    if model is not None:
        return model
    with open(build_dir / f"{tag}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            model = existing()
            if model is not None:
                return model
            shutil.rmtree(mdir, ignore_errors=True)
            (mdir / "obj").mkdir(parents=True)
            (mdir / f"{name}.v").write_text(text)
            src = mdir / f"{name}.verilator.v"
            src.write_text(vtext)
            cmd = ["verilator", *BUILD_FLAGS, *(["--trace"] if trace else []),
                   "--Mdir", str(mdir / "obj"), "--top-module", name, "-o", "rf_sim",
                   str(HARNESS_DIR / harness.main), str(src)]
            make = ["make", "-C", str(mdir / "obj"), "-f", f"V{name}.mk", *MAKE_FLAGS, "rf_sim"]
            t0 = time.perf_counter()
            log = []
            proc = subprocess.run(cmd, capture_output=True, text=True)
            log.append(" ".join(cmd) + "\n" + proc.stdout + proc.stderr)
            runtime = _runtime_dir(build_dir, trace)
            skip_ico = False
            if proc.returncode == 0:
                skip_ico = rewrite and patch_ico(mdir / "obj", name)
                defines = {**harness.defines(ports), "RF_SKIP_ICO": int(skip_ico)}
                (mdir / "obj" / "rf_config.h").write_text(
                    "// Written by sim/harness/verilator_backend.py: the model under test.\n"
                    "#pragma once\n"
                    f'#include "V{name}.h"\n'
                    f"typedef V{name} RfTop;\n"
                    + "".join(f"#define {k} {v}\n" for k, v in defines.items()))
                if runtime.exists():  # Verilator's own library, compiled once: make skips it
                    for obj in runtime.iterdir():
                        shutil.copyfile(obj, mdir / "obj" / obj.name)
                proc = subprocess.run(make, capture_output=True, text=True)
                log.append(" ".join(make) + "\n" + proc.stdout + proc.stderr)
            seconds = time.perf_counter() - t0
            log = "".join(log)
            (mdir / "build.log").write_text(log)
            if proc.returncode != 0 or not exe.exists():
                tail = "\n".join(log.splitlines()[-30:])
                raise ToolError(f"Verilator build of {name} failed (log in "
                                f"{mdir / 'build.log'}):\n{tail}")
            _save_runtime(runtime, mdir / "obj")
            stamp.write_text(json.dumps({"key": key, "name": name, "trace": trace,
                                         "build_seconds": seconds, "skip_ico": skip_ico,
                                         "verilator": verilator_version()}, indent=1))
            return Model(name, mdir, exe, key, trace, ports, seconds, False)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def frames_from_words(data, flags, data_width):
    """Output frames from data words and flags (bit 0 sof, bit 1 eol).

    The same result and the same framing errors as
    :func:`ridgeflow.sim.harness.pysim_backend.split_frames` (which it falls back to whenever the
    framing is not regular), vectorised for the regular case.
    """
    data = np.asarray(data, dtype=np.uint64)
    flags = np.asarray(flags, dtype=np.uint64)
    n = len(data)
    if n == 0:
        return []
    sof = (flags & np.uint64(1)).astype(bool)
    eol = (flags & np.uint64(2)).astype(bool)
    starts = np.flatnonzero(sof)
    frames, regular = [], len(starts) > 0 and starts[0] == 0
    if regular:
        bounds = [*starts.tolist(), n]
        for s, e in zip(bounds[:-1], bounds[1:]):
            ends = np.flatnonzero(eol[s:e])
            length = e - s
            if len(ends) == 0:
                regular = False
                break
            w = int(ends[0]) + 1
            if length % w or not np.array_equal(ends, np.arange(w - 1, length, w)):
                regular = False
                break
            frames.append(data[s:e].reshape(length // w, w).copy())
    if regular:
        return frames
    words = [int(d) | (int(f) & 1) << data_width | ((int(f) >> 1) & 1) << (data_width + 1)
             for d, f in zip(data.tolist(), flags.tolist())]
    return split_frames(words, 0, (1 << data_width) - 1, data_width, data_width + 1)


def _write_frames(path, frames, d_mask, ports, has_size):
    """The frame file of the testbenches (see ``harness_core.h``): every word masked with
    ``d_mask``; with ``has_size`` each frame's size must fit the frame_width /
    frame_height ports.  Returns the sizes ``(w, h)``."""
    sizes = []
    with open(path, "wb") as fp:
        np.array([len(frames)], dtype=np.uint64).tofile(fp)
        for f in frames:
            a = np.asarray(f, dtype=np.uint64)
            if a.ndim != 2 or 0 in a.shape:
                raise ValueError(f"frames must be non-empty 2-D arrays, not of shape {a.shape}")
            h, w = a.shape
            if has_size:
                for port, v in (("frame_width", w), ("frame_height", h)):
                    if v >= 1 << ports[port][1]:
                        raise ValueError(f"frame size {w}x{h} does not fit the {port} port "
                                         f"({ports[port][1]} bits)")
            np.array([w, h], dtype=np.uint64).tofile(fp)
            (a & np.uint64(d_mask)).tofile(fp)
            sizes.append((w, h))
    return sizes


#: Exit status of a testbench (``harness_core.h``, ``sensor_harness.cpp``).
EXIT_TIMEOUT, EXIT_AXI_ERROR = 3, 4


def run_model(model, frames, options=(), *, data_mask, check_size=False, timeout_factor=20,
              progress=None, vcd=None, streams=("--out",)):
    """Run the testbench of a built ``model`` on ``frames``; return ``(summary, streams)``.

    The one way a model runs, for every testbench of :data:`HARNESS_DIR`: the frames go
    to a temporary frame file (:func:`_write_frames` with ``data_mask`` and, when
    ``check_size``, the frame size checked against the frame_width / frame_height ports),
    the testbench runs as a subprocess with ``options`` (a list of command-line
    arguments besides ``--in``, the output files, ``--limit``, ``--progress`` and
    ``--vcd``), and its output files are read back.

    Parameters
    ----------
    model : Model
    frames : list of 2-D arrays
        The input frames (data words).
    options : sequence of str
        The testbench's other options (``--vblank``, the stall pattern, ...).
    timeout_factor : int
        The run fails (:class:`TimeoutError`) after ``timeout_factor`` cycles per input
        pixel, + 100000.
    progress : callable or None
        ``progress(outputs done, total)``, called while the testbench runs, as each of
        its progress lines arrives on stderr (about every 1 % of the outputs), and once at
        the end.
    vcd : path or None
        ``--vcd`` (the model must be a trace build).
    streams : sequence of str
        The testbench's output-file options (``--out``; ``--mask-out`` for the sensor).

    Returns
    -------
    summary : dict
        The JSON object the testbench printed on stdout.
    streams : dict
        ``{option: (N, 2) uint64 array}``: per output transfer the data word and the
        flags (bit 0 sof, bit 1 eol).

    Raises
    ------
    TimeoutError
        The testbench timed out (exit status 3), with its message.
    ToolError
        An AXI protocol error of the design (exit status 4), or any other failure.
    """
    n = sum(int(np.asarray(f).size) for f in frames)
    limit = timeout_factor * n + 100000
    if limit < 0 and n:
        raise TimeoutError(f"0 of {n} output pixels after 0 cycles")
    with tempfile.TemporaryDirectory(prefix="rf_vl_") as tmp:
        tmp = Path(tmp)
        _write_frames(tmp / "in.bin", frames, data_mask, model.ports, check_size)
        files = {opt: tmp / f"stream{k}.bin" for k, opt in enumerate(streams)}
        cmd = [str(model.exe), "--in", str(tmp / "in.bin"),
               *(a for opt, path in files.items() for a in (opt, str(path))),
               *map(str, options), "--limit", str(limit)]
        if progress is not None:
            cmd += ["--progress", str(max(1, min(65536, n // 100 or 1)))]
        if vcd is not None:
            Path(vcd).parent.mkdir(parents=True, exist_ok=True)
            cmd += ["--vcd", str(vcd)]
        errors = []
        with open(tmp / "stdout", "w+") as out:
            # stderr line by line as the testbench writes it (it flushes each progress line).
            proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.PIPE, text=True)
            for line in proc.stderr:
                if line.startswith("progress ") and progress is not None:
                    k, total = map(int, line.split()[1:3])
                    progress(k, total)
                else:
                    errors.append(line)
            rc = proc.wait()
            out.seek(0)
            stdout = out.read()
        message = "".join(errors).strip()
        if rc == EXIT_TIMEOUT:
            raise TimeoutError(message.removeprefix("timeout: "))
        if rc == EXIT_AXI_ERROR:
            raise ToolError(f"{model.name} broke the AXI4 protocol: "
                            + message.removeprefix("axi: "))
        if rc != 0:
            raise ToolError(f"{model.exe} failed ({rc}):\n{''.join(errors)}{stdout}")
        lines = [ln for ln in stdout.splitlines() if ln.startswith("{")]
        if not lines:
            raise ToolError(f"{model.exe} printed no summary:\n{''.join(errors)}{stdout}")
        summary = json.loads(lines[-1])
        out_streams = {opt: np.fromfile(path, dtype=np.uint64).reshape(-1, 2)
                       for opt, path in files.items()}
    if progress is not None and n:
        progress(int(summary["outputs"]), n)
    return summary, out_streams


def _pattern_args(pattern):
    try:
        p_in, p_out, seed = float(pattern.p_in), float(pattern.p_out), int(pattern.seed)
    except AttributeError:
        raise TypeError("The Verilator backend needs a ridgeflow.sim.harness.stall.StallPattern (p_in, p_out, "
                        f"seed), not {pattern!r}") from None
    return ["--p-in", p_in.hex(), "--p-out", p_out.hex(), "--seed", str(seed & _MASK64)]


def _build_dir(build_dir):
    """``build_dir`` as a path; None: the Verilator cache (:func:`cache_dir`)."""
    return cache_dir("verilator") if build_dir is None else Path(build_dir)


def _verilog_of(top_or_verilog, name, build_dir):
    if isinstance(top_or_verilog, (str, os.PathLike)):
        return Path(top_or_verilog), None
    name = name or "stage_top"
    text = verilog_text(top_or_verilog, name)
    src_dir = _build_dir(build_dir) / "src"
    src_dir.mkdir(parents=True, exist_ok=True)
    path = src_dir / f"{name}-{hashlib.sha256(text.encode()).hexdigest()[:16]}.v"
    if not path.exists():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return path, name


def run_frames(top_or_verilog, frames, pattern, vblank=10, vcd=None, name=None,
               build_dir=None, gtkw=None, traces=(), timeout_factor=20,
               progress=None, vcd_params=None, reset_cycles=2):
    """Stream ``frames`` (list of (H, W) arrays of data words) through the exported top.

    ``top_or_verilog`` is a stage top (exported on the fly as module ``name``,
    default ``stage_top``) or the path of a Verilog file written by
    :func:`ridgeflow.sim.toolchain.export.export_verilog`.  Returns ``(outputs, stats)`` as
    :func:`ridgeflow.sim.harness.pysim_backend.run_frames` does.

    With ``vcd`` (a path) the run uses the model's trace build and also writes
    a GTKWave save file (``gtkw``, default ``vcd`` with suffix ``.gtkw``) and
    the sidecar ``<vcd>.json`` (``vcd_params`` plus the output stream's signal
    names; see :mod:`ridgeflow.sim.harness.vcd_compare`).  ``traces`` is accepted for
    signature compatibility (the trace build records every signal).
    """
    t_start = time.perf_counter()
    verilog, name = _verilog_of(top_or_verilog, name, build_dir)
    t_build = time.perf_counter()
    model = build_model(verilog, name, build_dir, trace=vcd is not None)
    build_seconds = 0.0 if model.cached else time.perf_counter() - t_build
    ports = model.ports
    d_w, od_w = ports["s_axis_tdata"][1], ports["m_axis_tdata"][1]
    summary, streams = run_model(
        model, frames, ["--vblank", str(int(vblank)), *_pattern_args(pattern),
                        "--reset-cycles", str(int(reset_cycles))],
        data_mask=(1 << d_w) - 1, check_size=model.has_size, timeout_factor=timeout_factor,
        progress=progress, vcd=vcd)
    raw, rec = summary, streams["--out"]
    outputs = frames_from_words(rec[:, 0], rec[:, 1], od_w)
    stats = {k: raw[k] for k in MODEL_COUNTERS}
    stats["wall_seconds"] = time.perf_counter() - t_start
    stats.update(sim_seconds=raw["sim_seconds"], sim_cpu_seconds=raw["sim_cpu_seconds"],
                 sim_cycles_per_s=raw["sim_cycles_per_s"],
                 build_seconds=build_seconds, build_cached=model.cached,
                 reset_cycles=raw["reset_cycles"], model_dir=str(model.directory))
    if "error_cycles" in raw:
        stats["error_cycles"] = raw["error_cycles"]
    if vcd is not None:
        vcd = Path(vcd)
        gtkw = Path(gtkw) if gtkw is not None else vcd.with_suffix(".gtkw")
        from ridgeflow.sim.harness.vcd_compare import verilator_signals, write_sidecar, write_verilator_gtkw
        signals = verilator_signals(model.name)
        write_verilator_gtkw(gtkw, vcd, model.name, ports)
        write_sidecar(vcd, vcd_params, backend="verilator", signals=signals, data_width=od_w,
                      gtkw=gtkw, pattern=pattern, vblank=vblank, frames=frames)
    return outputs, stats


def bench_cycles_per_s(top, frames, pattern=None, vblank=10, name="bench_top",
                       build_dir=None):
    """Simulation speed of both backends on the same design and frames.

    Returns ``{"cycles", "pysim_cycles_per_s", "verilator_cycles_per_s",
    "speedup", "verilator_build_seconds", "verilator_build_cached",
    "pysim_wall_seconds", "verilator_wall_seconds", "outputs_match",
    "stats_match"}``; ``verilator_build_seconds`` is the time the model took to
    build (recorded when it was built, also when it is now cached).
    """
    from ridgeflow.sim.harness.pysim_backend import run_frames as pysim_run
    from ridgeflow.sim.harness.stall import StallPattern
    pattern = pattern if pattern is not None else StallPattern()
    v_out, v_stats = run_frames(top, frames, pattern, vblank, name=name, build_dir=build_dir)
    p_out, p_stats = pysim_run(top, frames, pattern, vblank)
    model = build_model(Path(v_stats["model_dir"]) / f"{name}.v", name, build_dir)
    return {
        "cycles": v_stats["cycles"],
        "pysim_cycles_per_s": p_stats["cycles"] / p_stats["wall_seconds"],
        "verilator_cycles_per_s": v_stats["sim_cycles_per_s"],
        "speedup": v_stats["sim_cycles_per_s"] * p_stats["wall_seconds"] / p_stats["cycles"],
        "verilator_build_seconds": model.build_seconds,
        "verilator_build_cached": v_stats["build_cached"],
        "pysim_wall_seconds": p_stats["wall_seconds"],
        "verilator_wall_seconds": v_stats["wall_seconds"],
        "outputs_match": len(v_out) == len(p_out) and all(
            a.shape == b.shape and np.array_equal(a, b) for a, b in zip(v_out, p_out)),
        "stats_match": all(v_stats[k] == p_stats[k] for k in MODEL_COUNTERS),
    }
