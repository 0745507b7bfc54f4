"""A registered tree of two-input adders: multi-operand sums on carry chains.

Yosys (``alumacc``/``maccmap``) turns a sum of three or more operands in one
combinational expression into a carry-save tree of full adders, which ABC then
maps into LUTs and wide multiplexers: on a LUT4 family (Virtex-II Pro,
Virtex-4) an 11-term sum of 20-bit values takes about 1,000 LUTs.  With a
register after every two-input addition each adder stays a ``$alu`` on a
carry chain, one LUT per bit (about 210 LUTs for the same sum), at the cost
of the registers and ``ceil(log2(terms))`` clocks of latency.
"""

from amaranth.hdl import Const, Signal, Value, signed

from ridgeflow.golden.fixedpoint import Interval

__all__ = ["tree_levels", "pipelined_sum"]


def tree_levels(terms):
    """Register levels of :func:`pipelined_sum` for ``terms`` operands (at least 1)."""
    if not isinstance(terms, int) or terms < 0:
        raise ValueError(f"Number of terms must be a non-negative integer, not {terms!r}")
    levels = 1
    while (1 << levels) < terms:
        levels += 1
    return levels


def pipelined_sum(m, ce, terms, name="sum"):
    """The exact sum of ``terms``, through :func:`tree_levels` register levels.

    Level by level, neighbouring operands are added in pairs and registered
    (a leftover operand is registered alone), until one operand is left; every
    register has the width of its proven range (interval arithmetic), so no
    bit is lost and none is wasted.  With one operand (or none: the sum 0) the
    result is a plain register.

    Fixed-point formats: integers; each term is ``(value, interval)`` with
    ``interval`` (:class:`~ridgeflow.golden.fixedpoint.Interval`) the range of ``value``
    (a signal, a slice or a constant, signed or unsigned).

    Latency: :func:`tree_levels` ``(len(terms))`` clocks of ``ce`` (every
    register loads when ``ce`` is high).  Throughput: one sum per clock.

    Parameters
    ----------
    m : Module
        Where the registers go (``m.d.sync``).
    ce : value-like
        Clock enable of every register.
    terms : sequence of (value-like, Interval)
        Operands and their ranges.
    name : str
        Prefix of the register names.

    Returns
    -------
    (Signal, Interval)
        The registered sum, ``signed`` of the width of its range, and the range.
    """
    level = [(Value.cast(v), iv) for v, iv in terms]
    if not level:
        level = [(Const(0, signed(1)), Interval(0, 0))]
    depth = 0
    while True:
        depth += 1
        nxt = []
        for k in range(0, len(level), 2):
            pair = level[k:k + 2]
            iv = pair[0][1] if len(pair) == 1 else pair[0][1] + pair[1][1]
            reg = Signal(signed(iv.bits), name=f"{name}_l{depth}_{k // 2}")
            expr = pair[0][0] if len(pair) == 1 else pair[0][0] + pair[1][0]
            with m.If(ce):
                m.d.sync += reg.eq(expr)
            nxt.append((reg, iv))
        level = nxt
        if len(level) == 1:
            return level[0]
