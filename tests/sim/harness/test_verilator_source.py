# amaranth: UnusedElaboratable=no
"""The Verilog rewrites behind the Verilator models (:mod:`ridgeflow.sim.harness.verilator_source`).

Each rewrite on small hand-written snippets in the shape Amaranth 0.5 writes (through
Yosys' Verilog backend: temporaries ``\\$N `` with their trailing space, the dummy
``if (\\$auto$verilog_backend...) begin end`` line in every process): what it must make of
them, and the cases where it must leave the text alone.  Then the whole chain on a small
exported design: the model built from the rewritten Verilog (with the patched ico
trigger) gives the same outputs and counters as the model built from the Verilog as
exported.
"""

import shutil

import numpy as np
import pytest

from ridgeflow.sim.harness import verilator_backend as vb
from ridgeflow.sim.harness.cache_dir import cache_dir
from ridgeflow.sim.harness.verilator_source import (clock_next_values, fold_resets, patch_ico,
                                                    replicate_concat_runs, verilator_source)
from ridgeflow.sim.toolchain.export import export_verilog

DUMMY = "    if (\\$auto$verilog_backend.cc:2542:dump_module$1 ) begin end\n"


def v(text):
    """A snippet written indented by four more spaces than Amaranth writes it, with the
    dummy line in place of ``@DUMMY@``."""
    lines = text.splitlines(keepends=True)
    assert all(ln.startswith("    ") for ln in lines)
    return "".join(ln[4:] for ln in lines).replace("@DUMMY@\n", DUMMY)


# A register with an enable and a synchronous reset, as Amaranth writes
# `with m.If(ce): m.d.sync += q.eq(d)`.
REGISTER = v("""\
      reg [7:0] q = 8'h00;
      reg [7:0] \\$4 ;
      always @(posedge clk)
        q <= \\$4 ;
      always @* begin
    @DUMMY@
        \\$4  = q;
        if (ce) begin
          \\$4  = d;
        end
        if (rst) begin
          \\$4  = 8'h00;
        end
      end
    """)

REGISTER_CLOCKED = v("""\
      reg [7:0] q = 8'h00;
      reg [7:0] \\$4 ;
      always @(posedge clk) begin
        if (ce) begin
          q <= d;
        end
        if (rst) begin
          q <= 8'h00;
        end
      end
    """)


def module(body, name="m"):
    return f"module {name}(clk, rst, ce, d, q);\n{body}endmodule\n"


# --- clock_next_values ------------------------------------------------------------------------

def test_next_value_moves_into_the_clocked_block():
    assert clock_next_values(REGISTER) == REGISTER_CLOCKED


def test_next_value_with_slices_and_a_case():
    src = v("""\
      reg [7:0] q = 8'h00;
      reg [7:0] \\$5 ;
      always @(posedge clk)
        q <= \\$5 ;
      always @* begin
    @DUMMY@
        \\$5  = q;
        casez (sel)
          2'h1:
              \\$5 [3:0] = a;
          2'h2:
              \\$5 [7:4] = b;
        endcase
      end
    """)
    assert clock_next_values(src) == v("""\
      reg [7:0] q = 8'h00;
      reg [7:0] \\$5 ;
      always @(posedge clk) begin
        casez (sel)
          2'h1:
              q[3:0] <= a;
          2'h2:
              q[7:4] <= b;
        endcase
      end
    """)


def test_next_value_without_a_hold_keeps_every_statement():
    # No `$N = q;` first: the first assignment is kept (q <= d on every edge).
    src = REGISTER.replace("    \\$4  = q;\n    if (ce) begin\n      \\$4  = d;\n    end\n",
                           "    \\$4  = d;\n")
    assert clock_next_values(src) == v("""\
      reg [7:0] q = 8'h00;
      reg [7:0] \\$4 ;
      always @(posedge clk) begin
        q <= d;
        if (rst) begin
          q <= 8'h00;
        end
      end
    """)


@pytest.mark.parametrize("change", [
    # Other logic reads the next value: it must stay a variable.
    lambda s: s + "  assign y = \\$4 ;\n",
    # The block reads its own temporary.
    lambda s: s.replace("      \\$4  = d;", "      \\$4  = \\$4  + d;"),
    # The block assigns something else too.
    lambda s: s.replace("    \\$4  = q;\n", "    \\$4  = q;\n    other = d;\n"),
    # The temporary feeds two registers.
    lambda s: s + "  always @(posedge clk)\n    q2 <= \\$4 ;\n",
    # It is a wire, not a reg of its own.
    lambda s: s.replace("  reg [7:0] \\$4 ;\n", "  wire [7:0] \\$4 ;\n"),
    # No register stores it.
    lambda s: s.replace("  always @(posedge clk)\n    q <= \\$4 ;\n", ""),
    # An assignment of a shape it does not know.
    lambda s: s.replace("      \\$4  = d;", "      \\$4  <= d;"),
], ids=["read-elsewhere", "self-read", "other-target", "two-flops", "wire", "no-flop",
        "unknown-assignment"])
def test_next_value_is_left_alone(change):
    src = change(REGISTER)
    assert clock_next_values(src) == src


# --- fold_resets ------------------------------------------------------------------------------

def test_reset_moves_into_the_flop_where_the_block_stays():
    # The block also assigns `other`: the next value stays comb logic, its reset moves.
    src = REGISTER.replace("    \\$4  = q;\n", "    \\$4  = q;\n    other = d;\n")
    assert clock_next_values(src) == src
    assert fold_resets(src) == v("""\
      reg [7:0] q = 8'h00;
      reg [7:0] \\$4 ;
      always @(posedge clk)
        if (rst) q <= 8'h00;
        else q <= \\$4 ;
      always @* begin
    @DUMMY@
        \\$4  = q;
        other = d;
        if (ce) begin
          \\$4  = d;
        end
      end
    """)


@pytest.mark.parametrize("change", [
    # Other logic sees the next value, which differs while rst is high.
    lambda s: s + "  assign y = \\$4 ;\n",
    # The reset value is not a constant.
    lambda s: s.replace("      \\$4  = 8'h00;", "      \\$4  = init;"),
    # The reset is not the block's last statement.
    lambda s: s.replace("      \\$4  = 8'h00;\n    end\n",
                        "      \\$4  = 8'h00;\n    end\n    if (ce2) begin\n      \\$4  = d;\n"
                        "    end\n"),
    # Another line of the block reads the temporary.
    lambda s: s.replace("    \\$4  = q;\n", "    \\$4  = q;\n    other = \\$4 ;\n"),
    # The temporary feeds two registers.
    lambda s: s + "  always @(posedge clk)\n    q2 <= \\$4 ;\n",
], ids=["read-elsewhere", "non-constant", "not-last", "read-in-block", "two-flops"])
def test_reset_is_left_alone(change):
    src = change(REGISTER)
    assert fold_resets(src) == src


# --- replicate_concat_runs --------------------------------------------------------------------

@pytest.mark.parametrize("src, out", [
    ("  assign \\$5  = { acc[10], acc[10], acc[10:2] };\n",
     "  assign \\$5  = { {2{acc[10]}}, acc[10:2] };\n"),
    ("  assign y = { \\o__payload$27 [7], \\o__payload$27 [7], \\o__payload$27 [7], x };\n",
     "  assign y = { {3{\\o__payload$27 [7]}}, x };\n"),
    ("  assign y = { 1'h0, 1'h0, 1'h0, a[3:0], b, b };\n",
     "  assign y = { {3{1'h0}}, a[3:0], {2{b}} };\n"),
])
def test_runs_become_replications(src, out):
    assert replicate_concat_runs(src) == out


@pytest.mark.parametrize("src", [
    "  assign y = { a[7], a[7] };\n",                  # fewer than three items
    "  assign y = { a, b, c };\n",                     # no run
    "  assign y = { a[7], b, a[7] };\n",               # repeats, not adjacent
    "  assign y = { a[7], a[7], a + b };\n",           # an expression
    "  assign y = { { a, b }, c, c };\n",              # a nested concatenation
    "    y = { a[7], a[7], a[7:3] };\n",               # not a continuous assignment
])
def test_concatenation_is_left_alone(src):
    assert replicate_concat_runs(src) == src


# --- verilator_source -------------------------------------------------------------------------

def test_verilator_source_rewrites_module_by_module():
    zero_init = ("  reg [15:0] mem [1:0];\n  initial begin\n    mem[0] = 16'h0000;\n"
                 "    mem[1] = 16'h0000;\n  end\n")
    rom = "  reg [3:0] rom [1:0];\n  initial begin\n    rom[0] = 4'h0;\n    rom[1] = 4'h5;\n  end\n"
    concat = "  assign s = { x[3], x[3], x[3:1] };\n"
    a = module(REGISTER + zero_init + rom + concat, "a")
    # The same temporary name in module b, read elsewhere there: b keeps it, a does not.
    b = module(REGISTER + "  assign y = \\$4 ;\n", "b")
    out = verilator_source(a + b)
    assert out == module(REGISTER_CLOCKED + "  reg [15:0] mem [1:0];\n" + rom
                         + "  assign s = { {2{x[3]}}, x[3:1] };\n", "a") + b


def test_verilator_source_leaves_other_text_alone():
    text = module("  assign q = d;\n  always @(posedge clk)\n    r <= d;\n")
    assert verilator_source(text) == text


# --- patch_ico --------------------------------------------------------------------------------

TRIGGER = "    vlSelf->__VicoTriggered.at(0U) = (0U == vlSelf->__VicoIterCount);\n"


def generated(name, ico_body, trigger=True):
    return (f"void V{name}___024root___eval_triggers__ico(V{name}___024root* vlSelf) {{\n"
            + (TRIGGER if trigger else "") + "}\n\n"
            f"VL_INLINE_OPT void V{name}___024root___ico_sequent__TOP__0(V{name}___024root* "
            f"vlSelf) {{\n{ico_body}\n}}\n")


def test_patch_ico(tmp_path):
    body = "    vlSelf->o = vlSelf->a & vlSelf->b;"
    (tmp_path / "Vt___024root__DepSet_h1__0.cpp").write_text(generated("t", body))
    (tmp_path / "Vt___024root__DepSet_h2__0.cpp").write_text("// no trigger here\n")
    assert patch_ico(tmp_path, "t")
    text = (tmp_path / "Vt___024root__DepSet_h1__0.cpp").read_text()
    assert text.startswith("extern bool rf_skip_ico;")
    assert ("vlSelf->__VicoTriggered.at(0U) = (0U == vlSelf->__VicoIterCount) && "
            "!rf_skip_ico;") in text
    assert (tmp_path / "Vt___024root__DepSet_h2__0.cpp").read_text() == "// no trigger here\n"


@pytest.mark.parametrize("files", [
    # The input-combinational logic reads clk: skipping it at the edge would be wrong.
    {"h1": generated("t", "    vlSelf->o = vlSelf->clk & vlSelf->a;")},
    # The trigger in two files (not the form this was checked with): no file is changed.
    {"h1": generated("t", "    vlSelf->o = vlSelf->a;"),
     "h2": generated("t", "    vlSelf->p = vlSelf->a;")},
    # No trigger of that exact form.
    {"h1": generated("t", "    vlSelf->o = vlSelf->a;", trigger=False)},
], ids=["reads-clk", "two-triggers", "no-trigger"])
def test_patch_ico_leaves_the_model_alone(tmp_path, files):
    for tag, text in files.items():
        (tmp_path / f"Vt___024root__DepSet_{tag}__0.cpp").write_text(text)
    assert not patch_ico(tmp_path, "t")
    for tag, text in files.items():
        assert (tmp_path / f"Vt___024root__DepSet_{tag}__0.cpp").read_text() == text


# --- the same outputs with and without the rewrites -------------------------------------------

needs_tools = pytest.mark.skipif(
    not all(shutil.which(t) for t in ("verilator", "g++", "make")),
    reason="verilator, g++ or make missing")


@needs_tools
def test_rewritten_model_gives_the_same_outputs(tmp_path):
    """A vertical [1, 2, 1] / 4 filter with line buffers, built from the rewritten Verilog
    and from the Verilog as exported: the same output transfers and counters, with input
    gaps and output back-pressure, over frames of three sizes."""
    from amaranth.hdl import unsigned
    from ridgeflow.hdl.stream.fir import FIR1D
    top = FIR1D([1, 2, 1], unsigned(8), 2, 10, "y", max_width=16, max_height=12)
    verilog = export_verilog(top, "fir_rewrites", tmp_path)[0]
    text = verilog.read_text()
    fast = verilator_source(text)
    # Every rewrite has something to do on this design (line buffers, sign extension,
    # registers with enables and resets).
    assert "initial begin" in text and "initial begin" not in fast
    assert fast.count("always @*") < text.count("always @*") / 2
    assert "{2{" in fast and "{2{" not in text
    build = cache_dir("verilator")
    plain = vb.build_model(verilog, build_dir=build, rewrite=False)
    model = vb.build_model(verilog, build_dir=build)
    assert plain.directory != model.directory
    assert (model.directory / "fir_rewrites.verilator.v").read_text() == fast
    assert (plain.directory / "fir_rewrites.verilator.v").read_text() == text
    rng = np.random.default_rng(7)
    sizes = [(6, 8), (5, 11), (12, 16)]
    frames = [rng.integers(0, 256, size, dtype=np.uint64) for size in sizes]
    options = ["--vblank", "2", "--p-in", (0.3).hex(), "--p-out", (0.4).hex(), "--seed", "5"]
    (s_plain, o_plain), (s_fast, o_fast) = [
        vb.run_model(m, frames, options, data_mask=0xFF, check_size=True) for m in (plain, model)]
    assert s_plain["skip_ico"] == 0
    np.testing.assert_array_equal(o_plain["--out"], o_fast["--out"])
    assert len(o_fast["--out"]) == sum(h * w for h, w in sizes)
    counters = (*vb.MODEL_COUNTERS, "outputs", "output_hold_cycles")
    assert {k: s_plain[k] for k in counters} == {k: s_fast[k] for k in counters}
    assert s_fast["gap_cycles"] > 0 and s_fast["output_hold_cycles"] > 0
