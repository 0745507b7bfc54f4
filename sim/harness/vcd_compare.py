"""Waveforms of stage runs, and their output stream checked against golden frames.

A run with a VCD (either backend; :func:`ridgeflow.sim.harness.backends.run_frames`) writes three files:

``FILE.vcd``
    the waveform: Amaranth's simulator (``pysim``) or a Verilator trace build;
``FILE.gtkw``
    a GTKWave save file with the clock and the input stream, output stream
    and sideband signals in groups;
``FILE.vcd.json``
    the *sidecar*: the run's parameters (the caller's dict: stage, config,
    crop, frames, sizes ...; plus ``backend``, ``vblank``, ``stall``,
    ``sizes``) and where the output stream is in the VCD:
    ``signals`` = ``{clk, valid, ready, data, sof, eol}`` (full hierarchical
    names as they appear in the VCD: scopes joined by ``.``, then the
    variable's reference, e.g. ``bench.top.o__valid`` or
    ``TOP.m_axis_tvalid``), ``bits`` = ``{name: [lsb, width]}`` (the bits of
    the named variable that hold it) and ``data_width``.

:func:`read_transfers` replays the VCD: a transfer is ``valid`` and ``ready``
both high at a rising edge of ``clk``, sampled as they were just before the
edge (values changed in the edge's own time step are after it: Amaranth's
testbench writes its inputs in the same time step as the edge).
:func:`compare_vcd` rebuilds the output frames from the transfers
(:func:`ridgeflow.sim.harness.pysim_backend.split_frames`) and compares them with the expected
frames pixel by pixel.

The VCD parser is a small streaming one (no dependency; only the sidecar's
signals are tracked), for the subset both writers emit: ``$scope`` /
``$var`` / ``$upscope`` headers, ``#time``, scalar (``0!``) and vector
(``b1010 #``) changes; ``x`` / ``z`` bits read as 0.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from ridgeflow.sim.harness.pysim_backend import split_frames

__all__ = ["read_vcd_header", "read_transfers", "read_frames", "compare_vcd", "load_sidecar",
           "sidecar_path", "write_sidecar", "run_pysim_vcd", "pysim_traces",
           "verilator_signals", "write_verilator_gtkw", "STREAM_SIGNALS"]

#: The output stream signals a sidecar names.
STREAM_SIGNALS = ("clk", "valid", "ready", "data", "sof", "eol")


def sidecar_path(vcd_path) -> Path:
    """``FILE.vcd`` -> ``FILE.vcd.json``."""
    return Path(str(vcd_path) + ".json")


def load_sidecar(sidecar_or_vcd) -> dict:
    """A sidecar dict from a dict, a sidecar path or the VCD's path."""
    if isinstance(sidecar_or_vcd, dict):
        return sidecar_or_vcd
    p = Path(sidecar_or_vcd)
    if p.suffix != ".json":
        p = sidecar_path(p)
    return json.loads(p.read_text())


def _jsonable(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, (set, tuple)):
        return list(x)
    raise TypeError(f"{type(x).__name__} is not JSON serialisable")


def write_sidecar(vcd, params, backend, signals, data_width, gtkw=None, pattern=None,
                  vblank=None, frames=None, bits=None) -> Path:
    """Write ``<vcd>.json``: ``params`` (the caller's), then the run's and the signals'."""
    side = dict(params or {})
    if pattern is not None:
        side.setdefault("stall", {"p_in": getattr(pattern, "p_in", None),
                                  "p_out": getattr(pattern, "p_out", None),
                                  "seed": getattr(pattern, "seed", None)})
    if vblank is not None:
        side.setdefault("vblank", vblank)
    if frames is not None:
        side.setdefault("sizes", [[int(np.shape(f)[1]), int(np.shape(f)[0])] for f in frames])
    missing = set(STREAM_SIGNALS) - set(signals)
    if missing:
        raise ValueError(f"sidecar signals missing: {', '.join(sorted(missing))}")
    side.update(backend=backend, vcd=Path(vcd).name,
                signals={k: signals[k] for k in STREAM_SIGNALS},
                bits={k: list(v) for k, v in (bits or {}).items()},
                data_width=int(data_width))
    if gtkw is not None:
        side["gtkw"] = Path(gtkw).name
    path = sidecar_path(vcd)
    from ridgeflow.golden.io.atomic import write_atomic
    write_atomic(path, json.dumps(side, indent=1, default=_jsonable) + "\n")
    return path


# --- VCD reading ------------------------------------------------------------------------------

def _tokens(fp):
    for line in fp:
        yield from line.split()


def read_vcd_header(fp) -> dict:
    """``{full name: (id code, width)}`` of every variable; ``fp`` is left after the header.

    Full names: scopes and reference joined by ``.`` (a bit range written as
    a separate token, as Verilator does, is dropped).
    """
    names, scopes = {}, []
    toks = _tokens(fp)
    for tok in toks:
        if tok == "$scope":
            _kind, scope = next(toks), next(toks)
            scopes.append(scope)
            _expect_end(toks)
        elif tok == "$upscope":
            scopes.pop()
            _expect_end(toks)
        elif tok == "$var":
            _type, width, code, ref = next(toks), int(next(toks)), next(toks), next(toks)
            _expect_end(toks)
            names[".".join([*scopes, ref])] = (code, width)
        elif tok == "$enddefinitions":
            _expect_end(toks)
            return names
        elif tok.startswith("$"):
            _expect_end(toks)     # $date, $version, $timescale, $comment: skip their text
    raise ValueError("VCD header has no $enddefinitions")


def _expect_end(toks):
    for tok in toks:
        if tok == "$end":
            return


def _resolve(names, name):
    if name in names:
        return names[name][0]
    raise KeyError(f"signal {name!r} is not in the VCD")


def _value(s):
    """A VCD value string ('0', '1', 'b1010', 'x' ...) as an int (x/z read as 0)."""
    if s[0] in "bB":
        s = s[1:]
    return int(s.translate(_XZ), 2)


_XZ = str.maketrans("xXzZuU-", "0000000")


def read_transfers(vcd_path, sidecar=None) -> list[int]:
    """Output words of the transfers in a VCD: ``data | sof << W | eol << (W + 1)``.

    ``W`` is the sidecar's ``data_width``; ``sidecar`` is a dict or a path
    (default: ``<vcd_path>.json``).
    """
    side = load_sidecar(sidecar if sidecar is not None else vcd_path)
    sig, bits = side["signals"], side.get("bits", {})
    dw = int(side["data_width"])
    with open(vcd_path) as fp:
        names = read_vcd_header(fp)
        codes = {k: _resolve(names, sig[k]) for k in STREAM_SIGNALS}
        sel = {}
        for k in ("data", "sof", "eol"):
            lsb, width = bits.get(k, (0, dw if k == "data" else 1))
            sel[k] = (int(lsb), (1 << int(width)) - 1)
        tracked = set(codes.values())
        cur, pending = {}, {}
        words = []
        c_clk, c_valid, c_ready = codes["clk"], codes["valid"], codes["ready"]

        def flush():
            new_clk = pending.get(c_clk)
            if new_clk is not None and new_clk == "1" and cur.get(c_clk) == "0":
                if _high(cur.get(c_valid)) and _high(cur.get(c_ready)):
                    word = 0
                    for shift, k in ((0, "data"), (dw, "sof"), (dw + 1, "eol")):
                        lsb, mask = sel[k]
                        word |= ((_value(cur.get(codes[k], "0")) >> lsb) & mask) << shift
                    words.append(word)
            cur.update(pending)
            pending.clear()

        toks = _tokens(fp)
        for tok in toks:
            c0 = tok[0]
            if c0 == "#":
                flush()
            elif c0 in "01xXzZ":
                code = tok[1:]
                if code in tracked:
                    pending[code] = tok[0]
            elif c0 in "bBrR":
                code = next(toks)
                if code in tracked:
                    pending[code] = tok
            elif c0 == "$":
                if tok in ("$comment",):
                    _expect_end(toks)
                # $dumpvars / $dumpon / $end ...: the values inside are plain changes
        flush()
    return words


def _high(v):
    return v is not None and v not in ("0", "x", "X", "z", "Z") and _value(v) != 0


def read_frames(vcd_path, sidecar=None) -> list[np.ndarray]:
    """The output frames of a VCD ((H, W) uint64 data words), framing checked."""
    side = load_sidecar(sidecar if sidecar is not None else vcd_path)
    dw = int(side["data_width"])
    return split_frames(read_transfers(vcd_path, side), 0, (1 << dw) - 1, dw, dw + 1)


def compare_vcd(vcd_path, expected_frames, sidecar=None, max_listed=10) -> dict:
    """Compare the output stream of a VCD with ``expected_frames`` (data words).

    Expected values are taken modulo ``2**data_width`` (signed data as its
    two's complement bits).  Returns ``{"ok", "mismatches", "frames",
    "frames_expected", "pixels", "mismatches_by_frame", "first_mismatches":
    [{frame, row, col, got, expected}], "shape_mismatches", "framing_error",
    "transfers", "backend", "vcd"}``; a missing, extra or differently sized
    frame counts all its pixels as mismatches.
    """
    side = load_sidecar(sidecar if sidecar is not None else vcd_path)
    dw = int(side["data_width"])
    mask = np.uint64((1 << dw) - 1)
    words = read_transfers(vcd_path, side)
    framing_error = None
    try:
        got = split_frames(words, 0, int(mask), dw, dw + 1)
    except ValueError as exc:
        framing_error, got = str(exc), []
    if isinstance(expected_frames, dict):
        # Only the frames the golden model defines (start-up frames have none).
        expected = {int(k): _as_words(f) & mask for k, f in expected_frames.items()}
        indices = sorted(expected)
    else:
        expected = {k: _as_words(f) & mask for k, f in enumerate(expected_frames)}
        indices = list(range(max(len(got), len(expected))))
    by_frame, first, shapes = [], [], []
    total = 0
    for idx in indices:
        g = got[idx] if idx < len(got) else None
        e = expected.get(idx)
        if g is None or e is None or g.shape != e.shape:
            count = int((e if e is not None else g).size)
            shapes.append({"frame": idx, "got": None if g is None else list(g.shape),
                           "expected": None if e is None else list(e.shape)})
        else:
            diff = np.argwhere(g != e)
            count = len(diff)
            for row, col in diff[:max(0, max_listed - len(first))]:
                first.append({"frame": idx, "row": int(row), "col": int(col),
                              "got": int(g[row, col]), "expected": int(e[row, col])})
        by_frame.append(count)
        total += count
    return {
        "ok": total == 0 and framing_error is None,
        "mismatches": total,
        "frames": len(got),
        "frames_expected": len(expected),
        "pixels": int(sum(e.size for e in expected.values())),
        "transfers": len(words),
        "mismatches_by_frame": by_frame,
        "first_mismatches": first,
        "shape_mismatches": shapes,
        "framing_error": framing_error,
        "backend": side.get("backend"),
        "vcd": str(vcd_path),
    }


def _as_words(frame):
    a = np.asarray(frame)
    if a.dtype.kind in "ib":
        return a.astype(np.int64).astype(np.uint64)
    return a.astype(np.uint64)


# --- writing VCDs -----------------------------------------------------------------------------

def verilator_signals(name) -> dict:
    """The sidecar signals of a Verilator trace of exported module ``name`` (top ports)."""
    return {"clk": "TOP.clk", "valid": "TOP.m_axis_tvalid", "ready": "TOP.m_axis_tready",
            "data": "TOP.m_axis_tdata", "sof": "TOP.m_axis_tuser", "eol": "TOP.m_axis_tlast"}


def write_verilator_gtkw(gtkw, vcd, name, ports) -> Path:
    """A GTKWave save file for a Verilator trace: clock, reset, stream groups, sideband."""
    from vcd.gtkw import GTKWSave

    def trace(g, port):
        width = ports[port][1]
        g.trace(f"TOP.{port}" + (f"[{width - 1}:0]" if width > 1 else ""),
                datafmt="hex" if width > 1 else "bin")

    gtkw = Path(gtkw)
    with open(gtkw, "w") as fp:
        g = GTKWSave(fp)
        g.dumpfile(str(Path(vcd).resolve()))
        g.treeopen("TOP")
        trace(g, "clk")
        trace(g, "rst")
        for label, prefix in (("input stream", "s_axis"), ("output stream", "m_axis")):
            with g.group(label):
                for s in ("tvalid", "tready", "tdata", "tuser", "tlast"):
                    trace(g, f"{prefix}_{s}")
        side = [p for p in ("frame_width", "frame_height", "error") if p in ports]
        if side:
            with g.group("sideband"):
                for p in side:
                    trace(g, p)
    return gtkw


def pysim_traces(top) -> list:
    """The ``traces`` for :func:`ridgeflow.sim.harness.pysim_backend.run_frames` (grouped in the .gtkw)."""
    groups = {"input stream": [top.i.valid, top.i.ready, top.i.payload],
              "output stream": [top.o.valid, top.o.ready, top.o.payload]}
    side = [getattr(top, n) for n in ("width", "height", "error") if hasattr(top, n)]
    if side:
        groups["sideband"] = side
    return [groups]


def _gtkw_traces(path):
    """``[(group path, trace name)]`` of a GTKWave save file (bit range suffix dropped)."""
    out, stack, flags = [], [], 0
    for line in Path(path).read_text().splitlines():
        if line.startswith("@"):
            flags = int(line[1:], 16)
        elif line.startswith("-"):
            if flags & 0x800000:            # TR_GRP_BEGIN
                stack.append(line[1:])
            elif flags & 0x1000000 and stack:  # TR_GRP_END
                stack.pop()
        elif line and not line.startswith(("[", "*")):
            out.append((tuple(stack), re.sub(r"\[\d+:\d+\]$", "", line.strip())))
    return out


def _pysim_signals(gtkw, vcd, top):
    """Sidecar signals of a pysim VCD, from the .gtkw Amaranth wrote for our traces."""
    from ridgeflow.sim.toolchain.export import _data_field
    lines = [n for g, n in _gtkw_traces(gtkw) if g[:1] == ("output stream",)]
    if len(lines) < 3:
        raise ValueError(f"unexpected GTKWave file {gtkw}: no output stream group")
    valid, ready, payload = lines[:3]
    scope, _, ref = payload.rpartition(".")
    d_off, d_w, sof_off, eol_off = _data_field(top.o)
    with open(vcd) as fp:
        names = read_vcd_header(fp)
    signals = {"valid": valid, "ready": ready}
    bits = {}
    for k, off, w in (("data", d_off, d_w), ("sof", sof_off, 1), ("eol", eol_off, 1)):
        field = f"{scope}.\\{ref.lstrip(chr(92))}.{k}"
        if field in names and names[field][1] == w:
            signals[k] = field
        else:                                   # the whole payload, bits selected
            signals[k] = payload
            bits[k] = [off, w]
    clk = f"{scope}.clk"
    if clk not in names:
        cands = sorted((n for n in names if n.rpartition(".")[2] == "clk"),
                       key=lambda n: n.count("."))
        if not cands:
            raise ValueError(f"no clk signal in {vcd}")
        clk = cands[0]
    signals["clk"] = clk
    return signals, bits, d_w, clk


def run_pysim_vcd(top, frames, pattern, vcd, params=None, vblank=10, gtkw=None, **kwargs):
    """:func:`ridgeflow.sim.harness.pysim_backend.run_frames` with a VCD, a grouped .gtkw and the sidecar."""
    from ridgeflow.sim.harness.pysim_backend import run_frames
    vcd = Path(vcd)
    vcd.parent.mkdir(parents=True, exist_ok=True)
    gtkw = Path(gtkw) if gtkw is not None else vcd.with_suffix(".gtkw")
    outputs, stats = run_frames(top, frames, pattern, vblank, vcd=str(vcd), gtkw=str(gtkw),
                                traces=pysim_traces(top), **kwargs)
    signals, bits, d_w, clk = _pysim_signals(gtkw, vcd, top)
    # Put the clock first in the save file (Amaranth lists only the traces).
    text = gtkw.read_text().splitlines(keepends=True)
    at = next((i for i, ln in enumerate(text) if ln.startswith("@")), len(text))
    text[at:at] = ["@28\n", f"{clk}\n"]
    gtkw.write_text("".join(text))
    write_sidecar(vcd, params, backend="pysim", signals=signals, bits=bits, data_width=d_w,
                  gtkw=gtkw, pattern=pattern, vblank=vblank, frames=frames)
    return outputs, stats
