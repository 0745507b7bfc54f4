"""Export a stage top as a Verilog module with AXI4-Stream video ports.

A *stage top* is a :class:`~amaranth.lib.wiring.Component` with members

- ``i``: ``In(stream.Signature(pixel_layout(data_shape)))``, the input pixels;
- ``o``: ``Out(stream.Signature(pixel_layout(out_shape)))``, the output pixels;
- ``width``, ``height``: ``In(...)``, the run-time frame size (optional);
- ``error``: ``Out(1)`` (optional).

:func:`export_verilog` wraps it in :class:`AXISWrapper`, whose ports follow the
AXI4-Stream video convention of Xilinx video IP (TUSER = start of frame, TLAST
= end of line), converts it with Amaranth's builtin Yosys and writes
``<out_dir>/<name>.v``.  The module's ports (Yosys chooses their order in
the module header; connect them by name):

=================  ====  ==========================================================
``clk``            in    the ``sync`` clock (all ports are synchronous to it)
``rst``            in    synchronous reset, active high
``s_axis_tdata``   in    input pixel data (``i.payload.data``, see *TDATA packing*)
``s_axis_tuser``   in    input start of frame (``i.payload.sof``)
``s_axis_tlast``   in    input end of line (``i.payload.eol``)
``s_axis_tvalid``  in
``s_axis_tready``  out
``m_axis_tdata``   out   output pixel data (``o.payload.data``)
``m_axis_tuser``   out   output start of frame
``m_axis_tlast``   out   output end of line
``m_axis_tvalid``  out
``m_axis_tready``  in
``frame_width``    in    run-time frame width (``width``), if the stage has it
``frame_height``   in    run-time frame height (``height``), if the stage has it
``error``          out   the stage's ``error`` flag, if it has one
=================  ====  ==========================================================

*TDATA packing*: TDATA is the pixel's ``data`` field alone, bit for bit as
:mod:`amaranth.lib.data` lays it out (first struct field / array element in the
lowest bits), i.e. the data word of :mod:`ridgeflow.sim.payload_codec`; the generated
file's header lists every field's offset and width.  The header also carries
one machine-readable line ``// ridgeflow-meta: {json}`` (port widths, fields,
stage parameters) that :mod:`ridgeflow.sim.harness.verilator_backend` reads.

:func:`lint` runs ``verilator --lint-only -Wall`` with :data:`LINT_WAIVERS`;
:func:`iverilog_compile` runs ``iverilog -g2005``.
"""

from __future__ import annotations

import contextlib
import json
import re
import shutil
import subprocess
from pathlib import Path

import amaranth
from amaranth.back import rtlil, verilog
from amaranth.hdl import Module, Shape
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.sim.payload_codec import fields

__all__ = ["AXISWrapper", "FAMILIES", "LINT_WAIVERS", "verilog_text", "export_verilog",
           "read_meta", "lint", "lint_pragmas", "iverilog_compile", "ToolError"]

#: Values of ``family``: the header only records it (no family-specific logic yet).
FAMILIES = ("generic", "xc2vp", "xc4v", "xc7")

#: Verilator warnings waived by :func:`lint`: only what Amaranth's Verilog always
#: emits, independent of the design.
LINT_WAIVERS = (
    # Yosys' write_verilog sizes constants and intermediates by its own rules
    # (`x < $signed(1'h0)`, `! col` on a vector, `level + r_rdy`, a 40-bit
    # operand compared with a 49-bit one); Verilog's context-determined widths
    # make them correct.  5.006 has no separate WIDTHEXPAND / WIDTHTRUNC.
    "-Wno-WIDTH",
    # Amaranth keeps every named signal, including the bits a block does not
    # read (the sof of a delayed payload, high bits of a wide product, unused
    # ports of library FIFOs and line buffers).
    "-Wno-UNUSEDSIGNAL",
    # All modules of a design are in one file, named `<top>.<sub>`; Verilator
    # wants one module per file named after it.
    "-Wno-DECLFILENAME",
    # `m.Switch` / `m.If` trees become `casez` without `default`: uncovered
    # values keep the value assigned before the case (the comb default).
    "-Wno-CASEINCOMPLETE",
)


def lint_pragmas() -> str:
    """Verilator metacomments that waive :data:`LINT_WAIVERS` in the file itself, so that a
    user's own ``verilator --lint-only -Wall FILE.v`` passes without flags (Icarus and
    synthesis tools read them as comments)."""
    names = [w.removeprefix("-Wno-") for w in LINT_WAIVERS]
    return ("// Lint: what Amaranth's Verilog always emits is waived for Verilator here (see\n"
            "// ridgeflow.sim.toolchain.export.LINT_WAIVERS); everything else is linted.\n"
            + "".join(f"/* verilator lint_off {n} */\n" for n in names))


class ToolError(RuntimeError):
    """An external tool (verilator, iverilog) failed; the message holds its output."""


def _data_field(stream):
    """``(offset, width)`` of the ``data`` bits and the offsets of sof, eol in a payload."""
    fs = fields(stream.payload.shape())
    data_fields = [v for k, v in fs.items() if k == "data" or k.startswith("data.")]
    if not data_fields or "sof" not in fs or "eol" not in fs:
        raise TypeError("Stage top streams must carry pixel payloads {data, sof, eol}, not "
                        f"{stream.payload.shape()!r}")
    off = min(v[0] for v in data_fields)
    width = sum(v[1] for v in data_fields)
    return off, width, fs["sof"][0], fs["eol"][0]


def _sub_fields(stream):
    """Fields of the payload's data, offsets relative to the data (TDATA bit 0)."""
    off = _data_field(stream)[0]
    out = {}
    for k, (o, w, s) in fields(stream.payload.shape()).items():
        if k == "data" or k.startswith("data."):
            out[k] = (o - off, w, s)
    return out


def _check_stage(top):
    for name in ("i", "o"):
        if not hasattr(top, name) or not hasattr(getattr(top, name), "payload"):
            raise TypeError(f"Stage top must have a pixel stream member {name!r}")
    for name in ("i", "o"):
        _data_field(getattr(top, name))


class AXISWrapper(wiring.Component):
    """A stage top behind AXI4-Stream video ports (see the module docstring).

    Parameters
    ----------
    top : wiring.Component
        The stage top (members ``i``, ``o``; optional ``width``, ``height``, ``error``).

    Members
    -------
    s_axis_tdata, s_axis_tuser, s_axis_tlast, s_axis_tvalid : In
    s_axis_tready : Out(1)
    m_axis_tdata, m_axis_tuser, m_axis_tlast, m_axis_tvalid : Out
    m_axis_tready : In(1)
    frame_width, frame_height : In, if ``top`` has ``width`` / ``height``
    error : Out(1), if ``top`` has ``error``
    """

    def __init__(self, top):
        _check_stage(top)
        self.top = top
        self.has_size = hasattr(top, "width") and hasattr(top, "height")
        self.has_error = hasattr(top, "error")
        i_off, i_w, _, _ = _data_field(top.i)
        o_off, o_w, _, _ = _data_field(top.o)
        members = {
            "s_axis_tdata": In(i_w), "s_axis_tuser": In(1), "s_axis_tlast": In(1),
            "s_axis_tvalid": In(1), "s_axis_tready": Out(1),
            "m_axis_tdata": Out(o_w), "m_axis_tuser": Out(1), "m_axis_tlast": Out(1),
            "m_axis_tvalid": Out(1), "m_axis_tready": In(1),
        }
        if self.has_size:
            members["frame_width"] = In(Shape.cast(top.width.shape()))
            members["frame_height"] = In(Shape.cast(top.height.shape()))
        if self.has_error:
            members["error"] = Out(1)
        super().__init__(members)

    def port_list(self):
        """The Amaranth port signals (without clk, rst), in the order the header lists them."""
        names = ["s_axis_tdata", "s_axis_tuser", "s_axis_tlast", "s_axis_tvalid",
                 "s_axis_tready", "m_axis_tdata", "m_axis_tuser", "m_axis_tlast",
                 "m_axis_tvalid", "m_axis_tready"]
        if self.has_size:
            names += ["frame_width", "frame_height"]
        if self.has_error:
            names.append("error")
        return [getattr(self, n) for n in names]

    def elaborate(self, platform):
        m = Module()
        top = self.top
        m.submodules.core = top
        i_off, i_w, i_sof, i_eol = _data_field(top.i)
        o_off, o_w, o_sof, o_eol = _data_field(top.o)
        pi = top.i.payload.as_value()
        po = top.o.payload.as_value()
        m.d.comb += [
            pi[i_off:i_off + i_w].eq(self.s_axis_tdata),
            pi[i_sof].eq(self.s_axis_tuser),
            pi[i_eol].eq(self.s_axis_tlast),
            self.m_axis_tdata.eq(po[o_off:o_off + o_w]),
            self.m_axis_tuser.eq(po[o_sof]),
            self.m_axis_tlast.eq(po[o_eol]),
            self.m_axis_tvalid.eq(top.o.valid),
            self.s_axis_tready.eq(top.i.ready),
        ]
        # An always_valid / always_ready inner stream has constant handshake
        # members: there is nothing to drive.
        if not top.i.signature.always_valid:
            m.d.comb += top.i.valid.eq(self.s_axis_tvalid)
        if not top.o.signature.always_ready:
            m.d.comb += top.o.ready.eq(self.m_axis_tready)
        if self.has_size:
            m.d.comb += [top.width.eq(self.frame_width), top.height.eq(self.frame_height)]
        if self.has_error:
            m.d.comb += self.error.eq(top.error)
        return m


def _check_name(name):
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name) or "__" in name:
        raise ValueError(f"Module name must be a Verilog identifier (letters, digits, single "
                         f"underscores, starting with a letter), not {name!r}")


def _header(wrapper, name, family, info):
    top = wrapper.top
    ports = [("clk", "in", 1, "clock (sync domain)"), ("rst", "in", 1, "synchronous reset, active high")]
    for sig in wrapper.port_list():
        member = wrapper.signature.members[sig.name]
        ports.append((sig.name, "in" if member.flow == In else "out", len(sig), ""))
    notes = {"s_axis_tuser": "start of frame (sof)", "s_axis_tlast": "end of line (eol)",
             "m_axis_tuser": "start of frame (sof)", "m_axis_tlast": "end of line (eol)",
             "s_axis_tdata": "input pixel data", "m_axis_tdata": "output pixel data",
             "frame_width": "run-time frame width", "frame_height": "run-time frame height",
             "error": "stage error flag (sticky)"}
    i_fields, o_fields = _sub_fields(top.i), _sub_fields(top.o)
    meta = {
        "name": name, "family": family,
        "ports": {p[0]: {"dir": p[1], "width": p[2]} for p in ports},
        "s_axis_tdata_fields": {k: list(v) for k, v in i_fields.items()},
        "m_axis_tdata_fields": {k: list(v) for k, v in o_fields.items()},
        "has_size": wrapper.has_size, "has_error": wrapper.has_error,
        "top_class": f"{type(top).__module__}.{type(top).__qualname__}",
    }
    meta.update(info or {})
    lines = [f"// {name}: ridgeflow stage top `{type(top).__module__}.{type(top).__qualname__}`",
             "// behind AXI4-Stream video ports (TUSER = start of frame, TLAST = end of line).",
             f"// Target family: {family} (annotation only: the Verilog is family-independent).",
             "// Generated by sim/toolchain/export.py from the Amaranth design; do not edit.",
             "//",
             "// Ports (all synchronous to clk; a transfer is TVALID & TREADY on a rising edge):"]
    for pname, pdir, pw, note in ports:
        rng = f"[{pw - 1}:0]" if pw > 1 else ""
        note = note or notes.get(pname, "")
        lines.append(f"//   {pdir:<3} {rng:>7} {pname:<14} {note}".rstrip())
    for label, fs in (("s_axis_tdata", i_fields), ("m_axis_tdata", o_fields)):
        lines.append("//")
        lines.append(f"// {label} packing (bit offset, width, signedness):")
        for k, (o, w, s) in fs.items():
            hi = o + w - 1
            lines.append(f"//   [{hi}:{o}] {k} {'signed' if s else 'unsigned'}({w})")
    for key in sorted(info or {}):
        if key not in ("name", "family"):
            lines.append(f"// {key}: {info[key]}")
    lines.append("//")
    lines.append("// ridgeflow-meta: " + json.dumps(meta, sort_keys=True))
    return "\n".join(lines) + "\n" + lint_pragmas()


def _fast_emit_memory(self, cell_idx, cell):
    """``rtlil.ModuleEmitter.emit_memory`` of Amaranth 0.5, with the init data's RTLIL
    constant written from the words (the same text).  Amaranth builds it as one net
    object per bit: for an on-chip frame store (80 k words of 48 bits) that was most of
    the export's minutes."""
    bits = len(cell.init) * cell.width
    if bits == 0:
        return _ORIGINAL_EMIT_MEMORY(self, cell_idx, cell)
    mask = (1 << cell.width) - 1
    data = "".join(format(row & mask, f"0{cell.width}b") for row in reversed(cell.init))
    memory_info = self.memories[cell_idx]
    self.builder.cell("$meminit_v2", ports={
        "ADDR": self.sigspec(),
        "DATA": f"{bits}'{data}",
        "EN": self.sigspec(rtlil._nir.Value.ones(cell.width)),
    }, parameters={
        "MEMID": memory_info.memid,
        "ABITS": 0,
        "WIDTH": cell.width,
        "WORDS": cell.depth,
        "PRIORITY": 0,
    }, src_loc=cell.src_loc)


_ORIGINAL_EMIT_MEMORY = getattr(getattr(rtlil, "ModuleEmitter", None), "emit_memory", None)


@contextlib.contextmanager
def _fast_memories():
    """Use :func:`_fast_emit_memory` while converting (only with the Amaranth 0.5 it
    reproduces; otherwise Amaranth's own)."""
    if _ORIGINAL_EMIT_MEMORY is None or not amaranth.__version__.startswith("0.5."):
        yield
        return
    rtlil.ModuleEmitter.emit_memory = _fast_emit_memory
    try:
        yield
    finally:
        rtlil.ModuleEmitter.emit_memory = _ORIGINAL_EMIT_MEMORY


_ZERO_INIT = re.compile(
    r"^  initial begin\n(?:    (?:\\\S+ |[A-Za-z_][\w$]*)\[\d+\] = \d+'[hdb]0+;\n)+  end\n", re.M)


def drop_zero_memory_inits(text):
    """Amaranth's Verilog without the ``initial`` blocks that set a memory to all zeros.

    Block RAMs start at zero without them (and Verilator builds with
    ``--x-initial 0``); with them Yosys reads, and Verilator compiles, one statement per
    word (307,200 for the obstacle pipeline's temporal memory at 640x480) and spends
    most of its time there.  Non-zero initialisers (ROMs) are kept.
    """
    return _ZERO_INIT.sub("", text)

def verilog_text(top, name, family="generic", info=None):
    """The Verilog text of ``top`` wrapped by :class:`AXISWrapper`, with the header.

    ``info`` (a dict of JSON-able values: stage, config, sizes ...) is recorded in
    the header.
    """
    _check_name(name)
    if family not in FAMILIES:
        raise ValueError(f"Family must be one of {', '.join(FAMILIES)}, not {family!r}")
    wrapper = AXISWrapper(top)
    ports = [p.as_value() if hasattr(p, "as_value") else p for p in wrapper.port_list()]
    with _fast_memories():
        text = verilog.convert(wrapper, name=name, ports=ports, emit_src=False)
    return _header(wrapper, name, family, info) + text


def export_verilog(top, name, out_dir, family="generic", info=None) -> list[Path]:
    from ridgeflow.golden.io.atomic import write_atomic
    """Write ``<out_dir>/<name>.v`` (see the module docstring); return the files written."""
    out_dir = Path(out_dir)
    text = verilog_text(top, name, family, info)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{name}.v"
    write_atomic(path, text)
    return [path]


def read_meta(path_or_text) -> dict:
    """The ``ridgeflow-meta`` header of an exported file (path or text)."""
    text = path_or_text
    if isinstance(path_or_text, Path) or (isinstance(path_or_text, str)
                                          and "\n" not in path_or_text):
        text = Path(path_or_text).read_text()
    m = re.search(r"^// ridgeflow-meta: (\{.*\})$", text, re.M)
    if m is None:
        raise ValueError("not a Verilog file exported by ridgeflow.sim.toolchain.export (no ridgeflow-meta header)")
    return json.loads(m.group(1))


def _run(cmd, what):
    if shutil.which(cmd[0]) is None:
        raise ToolError(f"{cmd[0]} is not installed (needed to {what})")
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise ToolError(f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n"
                        f"{proc.stdout}{proc.stderr}")
    return proc.stdout + proc.stderr


def lint(path, top_module=None, extra_args=()):
    """``verilator --lint-only -Wall`` with :data:`LINT_WAIVERS`; raises :class:`ToolError`.

    Returns Verilator's (empty on success) output.
    """
    path = Path(path)
    cmd = ["verilator", "--lint-only", "-Wall", *LINT_WAIVERS,
           "--top-module", top_module or path.stem, *extra_args, str(path)]
    return _run(cmd, "lint the Verilog")


def iverilog_compile(path, out="/dev/null"):
    """``iverilog -g2005 -o /dev/null FILE``; raises :class:`ToolError`."""
    return _run(["iverilog", "-g2005", "-o", str(out), str(Path(path))], "compile the Verilog")
