"""The Verilog a Verilator model is built from, and the patch of the generated model.

:func:`verilator_source` rewrites the Verilog that Amaranth exports (the text of
:func:`ridgeflow.sim.toolchain.export.verilog_text`) so that Verilator compiles it in a
fraction of the time and simulates it about twice as fast, with the same register values
at every clock edge; :func:`patch_ico` patches the C++ model Verilator generates so that
the testbench can skip a redundant pass of its ``eval()``.  Each rewrite works on the text
as Amaranth 0.5 (through Yosys' Verilog backend) writes it, matched exactly, and leaves
alone anything of another shape: a block it does not recognise is kept as it is, which
is always correct, only slower.

The shapes (``$N`` stands for a Yosys temporary, written ``\\$N `` in the text):

- a register: ``always @* begin $N = q; if (ce) $N = d; ... if (rst) $N = C; end``
  computes the next value, ``always @(posedge clk) q <= $N;`` stores it;
- a sign extension: ``assign y = { x [7], x [7], x [7], x [7:3] };``;
- a memory that Amaranth initialises to all zeros: ``initial begin mem[0] = 8'h00; ...
  end`` (removed by :func:`ridgeflow.sim.toolchain.export.drop_zero_memory_inits`).
"""

from __future__ import annotations

import collections
import re

from ridgeflow.sim.toolchain.export import drop_zero_memory_inits

__all__ = ["SOURCE_VERSION", "verilator_source", "clock_next_values", "fold_resets",
           "replicate_concat_runs", "patch_ico"]

#: Version of :func:`verilator_source` (part of the models' cache key): bump it when a
#: rewrite changes what the model does for the same output text.
SOURCE_VERSION = 2

# Amaranth's sync logic: `always @* begin $N = ...; if (rst) begin $N = C; end end` computes
# the next value, `always @(posedge clk) q <= $N;` stores it.
_COMB_RESET = re.compile(
    r"^  always @\* begin\n((?:    .*\n)*?)    if \(rst\) begin\n      (\\\$\d+ ) = "
    r"(\d+'[hdb][0-9a-fA-F]+);\n    end\n  end\n", re.M)
_FLOP = re.compile(r"^  always @\(posedge clk\)\n    (\S.*?) <= (\\\$\d+ );\n", re.M)
_MODULE = re.compile(r"^module .*?^endmodule\n", re.M | re.S)
_TEMP = re.compile(r"\\\$\d+ ")
_TEMP_DECL = re.compile(r"^  reg (?:\[\d+:0\] )?(\\\$\d+ );$", re.M)
_COMB_BLOCK = re.compile(r"^  always @\* begin\n((?:    .*\n)*?)  end\n", re.M)
_DUMMY = re.compile(r"^    if \(\\\$auto\$verilog_backend\S* \) begin end\n", re.M)
_CONCAT = re.compile(r"^(  assign \S.*? = )\{ (.*) \};$", re.M)
_CONCAT_ITEM = re.compile(
    r"(?:\\\S+ |[A-Za-z_][\w$]*)(?: ?\[\d+(?::\d+)?\])?|\d+'[hdb][0-9a-fA-F]+")


def verilator_source(text):
    """The Verilog that the model is built from: ``text`` (as exported) made faster to
    compile and to simulate, with the same register values at every clock edge.

    - Memories initialised to all zeros lose their ``initial`` block (the build uses
      ``--x-initial 0``): Verilator compiles one statement per word, minutes of compile
      time for an on-chip frame store.
    - Runs of one bit in a concatenation become a replication
      (:func:`replicate_concat_runs`).
    - Each register's next-value logic moves into its clocked block
      (:func:`clock_next_values`; where that does not apply, at least the synchronous
      reset does, :func:`fold_resets`), module by module.  Amaranth writes it as
      combinational ``always @*`` blocks that all read ``rst``, a top-level input;
      Verilator evaluates the logic fed by an input at every ``eval()`` (its "ico"
      region) and again after each edge, so all of the design ran twice a cycle, and
      every register kept a next-value copy.
    """
    text = drop_zero_memory_inits(text)
    text = replicate_concat_runs(text)
    return _MODULE.sub(lambda m: fold_resets(clock_next_values(m.group(0))), text)


def _temps(module):
    """``(uses, declared)``: how often each Yosys temporary ``$N`` occurs in ``module``,
    and how often it is declared as a plain ``reg``."""
    return (collections.Counter(_TEMP.findall(module)),
            collections.Counter(_TEMP_DECL.findall(module)))


def _flops(module):
    """``{$N: [matches of always @(posedge clk) q <= $N;]}``."""
    flops = {}
    for m in _FLOP.finditer(module):
        flops.setdefault(m.group(2), []).append(m)
    return flops


def _reads(var, line):
    """Whether ``line`` of a block reads ``var`` (anywhere but as the target of an
    assignment at its start)."""
    st = line.lstrip()
    return var in (st[len(var):] if st.startswith(var) else st)


def _apply(module, edits):
    """``module`` with the non-overlapping ``(start, end, replacement)`` edits made."""
    out, pos = [], 0
    for start, end, repl in sorted(edits):
        out.append(module[pos:start])
        out.append(repl)
        pos = end
    out.append(module[pos:])
    return "".join(out)


def fold_resets(module):
    """Move the synchronous reset of ``module``'s registers from the comb logic into the flops.

    ``if (rst) $N = C;`` at the end of the block that computes a register's next value
    becomes ``if (rst) q <= C; else q <= $N;`` in the register's clocked block: the same
    register values on every edge.  Only when ``$N`` feeds that one register and nothing
    else, so no other logic sees a different value while ``rst`` is high; ``module`` is
    returned as it is when nothing applies.
    """
    flops = _flops(module)
    folds = {}
    uses, declared = _temps(module)
    for m in _COMB_RESET.finditer(module):
        var = m.group(2)
        if len(flops.get(var, ())) != 1 or var in folds:
            continue
        body = m.group(1)
        # Inside its block the variable may only be assigned (possibly a slice of it).
        if any(var in ln and not ln.lstrip().startswith(var) for ln in body.splitlines()):
            continue
        outside = uses[var] - body.count(var) - 2   # the reset and the flop
        if declared[var] != 1 or outside != 1:
            continue
        folds[var] = m
    if not folds:
        return module
    edits = [(m.start(), m.end(), f"  always @* begin\n{m.group(1)}  end\n")
             for m in folds.values()]
    for var, m in folds.items():
        f = flops[var][0]
        edits.append((f.start(), f.end(),
                      f"  always @(posedge clk)\n    if (rst) {f.group(1)} <= {m.group(3)};\n"
                      f"    else {f.group(1)} <= {var};\n"))
    return _apply(module, edits)


def clock_next_values(module):
    """Compute each register's next value inside its clocked block.

    Amaranth's ``always @* begin $N = q; if (ce) $N = d; ... if (rst) $N = C; end`` and
    ``always @(posedge clk) q <= $N;`` become ``always @(posedge clk) begin if (ce) q <= d;
    ... if (rst) q <= C; end``: the same statements on the same (pre-edge) values, with
    non-blocking assignments to ``q`` in place of blocking ones to ``$N`` (the last one
    wins in both).  Only for ``$N`` that the block assigns (whole or a slice) and never
    reads, that feeds that one register and nothing else, in a block that assigns nothing
    else.  Verilator then evaluates the next-value logic once, at the edge, instead of
    after every change of its inputs, and keeps no ``$N``.  ``module`` is returned as it
    is when nothing applies.
    """
    flops = _flops(module)
    edits = []
    uses, declared = _temps(module)
    for m in _COMB_BLOCK.finditer(module):
        body = _DUMMY.sub("", m.group(1))
        stmts = [ln.strip() for ln in body.splitlines() if ln.rstrip().endswith(";")]
        if not stmts:
            continue
        var = stmts[0].split(" ", 1)[0] + " "
        if not var.startswith("\\$") or len(flops.get(var, ())) != 1:
            continue
        if any(not st.startswith(var) for st in stmts):
            continue
        if any(_reads(var, ln) for ln in body.splitlines()):
            continue
        if uses[var] - m.group(1).count(var) != 2 or declared[var] != 1:  # declaration, flop
            continue
        f = flops[var][0]
        q = f.group(1)
        lines = body.splitlines(keepends=True)
        first = lines[0].strip() if lines else ""
        if first == f"{var} = {q};" or first == f"{var} = {q} ;":
            lines = lines[1:]                                     # q <= q
        new = []
        for ln in lines:
            ind = ln[:len(ln) - len(ln.lstrip())]
            st = ln.lstrip()
            if st.startswith(var):
                rest = st[len(var):]
                if rest.startswith(" = "):
                    st = f"{q} <= {rest[3:]}"
                elif rest.startswith("["):
                    sl, _, val = rest.partition("] = ")
                    st = f"{q}{sl}] <= {val}"
                else:
                    new = None
                    break
            new.append(ind + st)
        if new is None:
            continue
        edits.append((m.start(), m.end(), ""))
        edits.append((f.start(), f.end(),
                      "  always @(posedge clk) begin\n" + "".join(new) + "  end\n"))
    if not edits:
        return module
    return _apply(module, edits)


def _replicate_runs(match):
    items = match.group(2).split(", ")
    if len(items) < 3 or not all(_CONCAT_ITEM.fullmatch(it) for it in items):
        return match.group(0)
    out, i = [], 0
    while i < len(items):
        j = i
        while j + 1 < len(items) and items[j + 1] == items[i]:
            j += 1
        out.append(items[i] if j == i else f"{{{j - i + 1}{{{items[i]}}}}}")
        i = j + 1
    if len(out) == len(items):
        return match.group(0)
    return f"{match.group(1)}{{ {', '.join(out)} }};"


def replicate_concat_runs(text):
    """``assign y = { x [7], x [7], x [7], x [7:3] };`` (how Amaranth's Verilog
    sign-extends a shift) as ``assign y = { {3{x [7]}}, x [7:3] };``: Verilator builds the
    former bit by bit, with the expression behind ``x`` copied into every bit.

    Only for concatenations of at least three items that are all plain signals, bit or
    part selects of them, or sized constants (any other item, such as an operator or a
    nested concatenation, leaves the line as it is); runs of one item become one
    replication.
    """
    return _CONCAT.sub(_replicate_runs, text)


_ICO_TRIGGER = "vlSelf->__VicoTriggered.at(0U) = (0U == vlSelf->__VicoIterCount);"


def patch_ico(obj_dir, name):
    """Let the harness skip the redundant input-combinational pass of the edge eval().

    Verilator 5 runs its "ico" region (all logic fed by top-level inputs other
    than clocks) at the start of every ``eval()``.  The harness calls
    ``eval()`` twice a cycle: after changing the inputs (clk low) and at the
    rising edge, when only clk has changed, so the second pass recomputes
    exactly what the first computed (the logic fed by ``m_axis_tready``, the
    frame size and the input stream; on Amaranth's own Verilog, where every
    register's next value reads ``rst``, it was all of the design).  The patch
    makes the ico trigger of model ``V<name>`` in ``obj_dir`` also test a flag
    (``rf_skip_ico``, defined by ``harness_core.h``) that the harness sets around the
    edge ``eval()``.  It is applied only when the generated trigger has the exact form
    of the Verilator versions this was checked with (once, in one file) and the ico
    logic does not read ``clk``; otherwise the model is left as generated.  Returns
    whether it was applied.
    """
    files = sorted(obj_dir.glob(f"V{name}___024root__DepSet_*.cpp"))
    if any("vlSelf->clk" in _ico_bodies(path.read_text()) for path in files):
        return False
    found = []
    for path in files:
        text = path.read_text()
        if f"___eval_triggers__ico(V{name}___024root* vlSelf) {{" in text and _ICO_TRIGGER in text:
            found.append((path, text))
    if len(found) != 1 or found[0][1].count(_ICO_TRIGGER) != 1:
        return False
    path, text = found[0]
    text = text.replace(_ICO_TRIGGER, _ICO_TRIGGER[:-1] + " && !rf_skip_ico;")
    path.write_text("extern bool rf_skip_ico;  // sim/harness/verilator_source.py\n" + text)
    return True


def _ico_bodies(text):
    """The bodies of the ``___ico_sequent__*`` functions in a generated model's source."""
    out = []
    for m in re.finditer(r"___ico_sequent__\w*\([^)]*\) \{\n", text):
        end = text.find("\n}\n", m.end())
        out.append(text[m.end():end])
    return "".join(out)
