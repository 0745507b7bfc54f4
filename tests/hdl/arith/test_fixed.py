"""ridgeflow.hdl.arith.fixed against ridgeflow.golden.fixedpoint and Python integers, exhaustively over small shapes."""

import random

import pytest
from amaranth.hdl import Module, Signal, signed, unsigned
from amaranth.sim import Simulator

from ridgeflow.golden import fixedpoint as gold
from ridgeflow.hdl.arith.fixed import (add_with_carry, bit_length, const_dot, const_multiply,
                                       csd_digits, nonrestoring_step, round_shift, saturate,
                                       to_signed)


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


def all_values(shape):
    if shape.signed:
        return range(-(1 << (shape.width - 1)), 1 << (shape.width - 1))
    return range(1 << shape.width)


def wrap(x, width, is_signed):
    """``x`` modulo ``2**width``, as a signal of that width and signedness reads it."""
    x &= (1 << width) - 1
    return x - (1 << width) if is_signed and x >> (width - 1) else x


def evaluate(inputs, exprs, vectors):
    """Set ``inputs`` to every tuple of ``vectors``; the values of ``exprs`` for each."""
    m = Module()
    outs = []
    for e in exprs:
        o = Signal(e.shape())
        m.d.comb += o.eq(e)
        outs.append(o)
    results = []

    async def bench(ctx):
        for vec in vectors:
            for sig, x in zip(inputs, vec):
                ctx.set(sig, x)
            results.append([ctx.get(o) for o in outs])

    sim = Simulator(m)
    sim.add_testbench(bench)
    sim.run()
    return results


#: Negative, zero, powers of two (both signs), odd, even, runs of ones (7, 15, 31),
#: and the masks' taps (3, 5, 6, 17, 73, 136).
CONSTANTS = sorted({*range(-17, 18), 31, -31, 32, -32, 64, 73, -73, 100, 127, -128, 136, -136,
                    255, 257, -1000, 1023, 4096})


def naf_weight(c):
    """Fewest non-zero digits of any signed binary form of ``c`` (brute force)."""
    best = {0: 0}
    frontier = {0}
    for k in range(1, 8):
        frontier = {x + d * (1 << s) for x in frontier for s in range(14) for d in (1, -1)}
        for x in frontier:
            best.setdefault(x, k)
        if c in best:
            return best[c]
    raise AssertionError(c)


@pytest.mark.parametrize("c", [c for c in range(-300, 301)] + [2 ** 40 - 1, -(2 ** 33) + 5])
def test_csd_digits(c):
    digits = csd_digits(c)
    assert sum(d << s for s, d in digits) == c
    assert all(d in (1, -1) for _, d in digits)
    shifts = [s for s, _ in digits]
    assert all(b - a >= 2 for a, b in zip(shifts, shifts[1:]))      # non-adjacent
    if digits:
        assert digits[-1][1] == (1 if c > 0 else -1)


def test_csd_digits_are_fewest():
    for c in range(-100, 101):
        assert len(csd_digits(c)) == naf_weight(c), c
    assert csd_digits(0) == [] and csd_digits(1) == [(0, 1)] and csd_digits(-8) == [(3, -1)]
    assert csd_digits(7) == [(0, -1), (3, 1)] and csd_digits(73) == [(0, 1), (3, 1), (6, 1)]


@pytest.mark.parametrize("shape", [signed(6), unsigned(5), signed(1), unsigned(1), signed(2)])
def test_const_multiply_exhaustive(shape):
    a = Signal(shape)
    exprs, checks = [], []
    for c in CONSTANTS:
        exact = const_multiply(a, c)
        lo = min(x * c for x in all_values(shape))
        hi = max(x * c for x in all_values(shape))
        is_signed = shape.signed or c < 0
        # The exact shape: the signedness of a * c, and the fewest bits for its range.
        assert exact.shape().signed == is_signed, c
        if is_signed:
            assert len(exact) == gold.signed_bits_for(lo, hi), c
        else:
            assert len(exact) == max(hi.bit_length(), 1), c
        exprs.append(exact)
        checks.append((c, None, is_signed))
        for width in (1, 3, len(exact) + 3):
            e = const_multiply(a, c, width=width)
            assert len(e) == width and e.shape().signed == is_signed
            exprs.append(e)
            checks.append((c, width, is_signed))
    vectors = [(x,) for x in all_values(shape)]
    for (x,), got in zip(vectors, evaluate([a], exprs, vectors)):
        for (c, width, is_signed), g in zip(checks, got):
            want = x * c if width is None else wrap(x * c, width, is_signed)
            assert g == want, (shape, x, c, width)


@pytest.mark.parametrize("shape", [signed(13), unsigned(16), signed(34)])
def test_const_multiply_random_wide(shape):
    rng = random.Random(shape.width * 2 + shape.signed)
    a = Signal(shape)
    consts = CONSTANTS + [rng.randrange(-(1 << 20), 1 << 20) for _ in range(20)]
    exprs = [const_multiply(a, c) for c in consts]
    values = all_values(shape)
    vectors = [(v,) for v in [*values[:3], *values[-3:]]]
    vectors += [(rng.choice(values),) for _ in range(200)]
    for (x,), got in zip(vectors, evaluate([a], exprs, vectors)):
        assert got == [x * c for c in consts], x


def test_const_multiply_builds_no_multiplier():
    a = Signal(signed(9))
    for c in CONSTANTS:
        assert "(*" not in repr(const_multiply(a, c)), c
    # Powers of two, 1 and 0 need no adder either; 7 = 8 - 1 one subtraction.
    for c in (0, 1, 2, 64, 4096):
        r = repr(const_multiply(a, c))
        assert "(+" not in r and "(-" not in r, c
    r = repr(const_multiply(a, 7))
    assert r.count("(-") == 1 and "(+" not in r
    assert const_multiply(a, 1) is a or repr(const_multiply(a, 1)) == repr(a.as_signed())


@pytest.mark.parametrize("shapes,constants", [
    ((unsigned(3), unsigned(3), unsigned(3), unsigned(3), unsigned(3)), (1, -8, 0, 8, -1)),
    ((signed(3), unsigned(2), signed(4)), (3, 6, -5)),
    ((signed(4), signed(4), signed(4)), (-1, -2, -4)),
    ((unsigned(4), unsigned(4)), (0, 0)),
    ((signed(3), signed(3), signed(3)), (2, 4, 2)),
    # Equal magnitudes of several digits are grouped: 17 (a - e) + 136 (d - b).
    ((unsigned(3), unsigned(3), unsigned(3), unsigned(3), unsigned(3)), (17, -136, 0, 136, -17)),
    ((signed(3), unsigned(2), signed(4), signed(2)), (-3, -3, 3, 5)),
    ((signed(4), signed(4), signed(4)), (-7, -7, -7)),
])
def test_const_dot(shapes, constants):
    sigs = [Signal(s) for s in shapes]
    exact = const_dot(sigs, constants)
    narrow = const_dot(sigs, constants, width=4)
    rng = random.Random(1)
    vectors = [tuple(rng.choice(all_values(s)) for s in shapes) for _ in range(300)]
    vectors += [tuple(min(all_values(s)) for s in shapes),
                tuple(max(all_values(s)) for s in shapes)]
    is_signed = any(s.signed for s in shapes) or any(c < 0 for c in constants)
    assert exact.shape().signed == is_signed and narrow.shape().signed == is_signed
    lo = sum(min(c * min(all_values(s)), c * max(all_values(s))) for s, c in zip(shapes, constants))
    hi = sum(max(c * min(all_values(s)), c * max(all_values(s))) for s, c in zip(shapes, constants))
    assert len(exact) == (gold.signed_bits_for(lo, hi) if is_signed else max(hi.bit_length(), 1))
    for vec, (g, n) in zip(vectors, evaluate(sigs, [exact, narrow], vectors)):
        want = sum(x * c for x, c in zip(vec, constants))
        assert g == want and n == wrap(want, 4, is_signed), vec


def test_const_errors():
    a = Signal(signed(8))
    with pytest.raises(TypeError, match=r"^Constant must be an integer, not 1.5$"):
        const_multiply(a, 1.5)
    with pytest.raises(TypeError, match=r"^Constant must be an integer, not True$"):
        const_multiply(a, True)
    with pytest.raises(TypeError, match=r"^Constant must be an integer, not '3'$"):
        csd_digits("3")
    with pytest.raises(ValueError, match=r"^Width must be a positive integer, not 0$"):
        const_multiply(a, 3, width=0)
    with pytest.raises(ValueError, match=r"^Need one constant per value, not 1 constants for "
                                         r"2 values$"):
        const_dot([a, a], [1])


def test_add_with_carry_every_small_operand():
    a, b, c = Signal(4), Signal(signed(3)), Signal()
    vectors = [(x, y, z) for x in range(16) for y in range(-4, 4) for z in (0, 1)]
    got = evaluate([a, b, c], [add_with_carry(a, b, c, 5)], vectors)
    assert [g[0] for g in got] == [(x + y + z) % 32 for x, y, z in vectors]


def test_nonrestoring_step_gives_the_restoring_quotient_bits():
    """Every dividend below d * 2**4 and every 4-bit divisor: four steps give the same
    quotient as floor division (the restoring bits), and every partial remainder stays
    in [-d, d)."""
    part, bit, d = Signal(signed(5)), Signal(), Signal(4)
    new, q_bit = nonrestoring_step(part, bit, d)
    assert new.shape() == signed(5)
    vectors = [(p, b, dv) for p in range(-16, 16) for b in (0, 1) for dv in range(1, 16)]
    table = {v: tuple(r) for v, r in zip(vectors, evaluate([part, bit, d], [new, q_bit],
                                                           vectors))}
    for dv in range(1, 16):
        for n in range(dv * 16):
            p, q = n >> 4, 0
            for i in reversed(range(4)):
                assert -dv <= p < dv
                p, qb = table[p, (n >> i) & 1, dv]
                q = 2 * q + qb
            assert q == n // dv, (n, dv)
    with pytest.raises(ValueError, match=r"^the partial remainder needs 5 bits for a 4-bit "
                                         r"divisor, not 4$"):
        nonrestoring_step(Signal(signed(4)), bit, d)


@pytest.mark.parametrize("width", [1, 2, 3, 5, 8, 19, 36])
def test_bit_length_is_the_golden_models(width):
    """The priority encoder against the golden bit_length: every value of small widths,
    every power of two and its neighbours and random values of the wide ones."""
    import numpy as np
    from ridgeflow.golden.flow.ridge import bit_length as golden_bit_length
    x = Signal(unsigned(width))
    y = Signal(range(width + 1))
    m = Module()
    m.d.comb += y.eq(bit_length(x))
    rng = random.Random(width)
    vals = list(range(min(1 << width, 256)))
    vals += [v for k in range(width) for v in ((1 << k) - 1, 1 << k, (1 << k) + 1)
             if v < (1 << width)]
    vals += [rng.getrandbits(width) for _ in range(200)] + [(1 << width) - 1]
    want = golden_bit_length(np.array(vals, np.int64)).tolist()
    got = []

    async def tb(ctx):
        for v in vals:
            ctx.set(x, v)
            got.append(ctx.get(y))

    sim = Simulator(m)
    sim.add_testbench(tb)
    sim.run()
    assert got == want
    assert len(y) == (width).bit_length()
