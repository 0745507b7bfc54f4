"""hdl.fixed against golden.fixedpoint, exhaustively over small shapes."""

import pytest
from amaranth.hdl import Module, Signal, signed, unsigned
from amaranth.sim import Simulator

from golden import fixedpoint as gold
from hdl.fixed import round_shift, saturate, to_signed


def ref_ops(x, shift, bits):
    return gold.saturate(gold.round_shift(x, shift), bits), gold.round_shift(x, shift)


def rtl_ops(in_shape, shift, bits):
    """Evaluate round_shift and saturate(round_shift(.)) over every input value."""
    m = Module()
    a = Signal(in_shape)
    rs = Signal(signed(len(a) + 2))
    sat = Signal(signed(bits))
    rs_expr = round_shift(a, shift)
    sat_expr = saturate(rs_expr, bits)
    assert sat_expr.shape() == signed(bits)
    m.d.comb += [rs.eq(rs_expr), sat.eq(sat_expr)]
    results = {}

    async def bench(ctx):
        lo = -(1 << (len(a) - 1)) if in_shape.signed else 0
        hi = (1 << (len(a) - 1)) - 1 if in_shape.signed else (1 << len(a)) - 1
        for x in range(lo, hi + 1):
            ctx.set(a, x)
            results[x] = (ctx.get(sat), ctx.get(rs))

    sim = Simulator(m)
    sim.add_testbench(bench)
    sim.run()
    return results


@pytest.mark.parametrize("in_shape", [signed(7), unsigned(6), signed(1)])
@pytest.mark.parametrize("shift", [0, 1, 2, 3])
@pytest.mark.parametrize("bits", [1, 2, 4, 8])
def test_round_shift_saturate(in_shape, shift, bits):
    results = rtl_ops(in_shape, shift, bits)
    for x, got in results.items():
        assert got == ref_ops(x, shift, bits), x


def test_to_signed():
    m = Module()
    u = Signal(unsigned(3))
    s = Signal(signed(3))
    o1, o2 = Signal(signed(6)), Signal(signed(6))
    m.d.comb += [o1.eq(to_signed(u, 5)), o2.eq(to_signed(s, 5))]

    async def bench(ctx):
        for v in range(8):
            ctx.set(u, v)
            assert ctx.get(o1) == v
        for v in range(-4, 4):
            ctx.set(s, v)
            assert ctx.get(o2) == v

    sim = Simulator(m)
    sim.add_testbench(bench)
    sim.run()


def test_saturate_elided():
    a = Signal(signed(4))
    # A value that already fits is only re-typed: no comparator in the expression.
    assert "<" not in repr(saturate(a, 8)) and ">" not in repr(saturate(a, 8))
    assert "<" in repr(saturate(a, 3))


def test_errors():
    a = Signal(signed(8))
    with pytest.raises(ValueError, match=r"^Shift must be a non-negative integer, not -1$"):
        round_shift(a, -1)
    with pytest.raises(ValueError, match=r"^Shift must be a non-negative integer, not 1.5$"):
        round_shift(a, 1.5)
    with pytest.raises(ValueError, match=r"^Width must be a positive integer, not 0$"):
        saturate(a, 0)
    with pytest.raises(ValueError, match=r"^Width must be a positive integer, not 0$"):
        to_signed(a, 0)
