"""BurstReader against a reference of its contract, clock by clock, with back-pressure.

Two references: :func:`burst_requests`, the bursts a run is cut into (consecutive
burst-aligned addresses, full bursts and one shorter last one), and
:func:`reader_reference`, the documented timing and credit rule, one clock at a time:
``ar.valid`` is ``busy`` and "the FIFO has room for a whole burst besides the beats
requested and not yet popped"; a run's first request comes the clock after ``start``;
a ``pop`` frees its credit for the next clock.  The bench drives the same random
arbiter ``ready`` and consumer ``pop`` (a pop only of a beat that is in the FIFO) into
both and compares the traces exactly.
"""

import numpy as np
import pytest
from amaranth.sim import Simulator

from ridgeflow.hdl.memory.burst_reader import BurstReader

DATA_WIDTH, ADDR_WIDTH = 64, 20


def burst_requests(addr, beats, burst_beats, data_width=DATA_WIDTH):
    """``[(byte address, AxLEN)]`` of a run of ``beats`` beats from ``addr``."""
    step = burst_beats * data_width // 8
    return [(addr + k * step, min(burst_beats, beats - k * burst_beats) - 1)
            for k in range(-(-beats // burst_beats))]


def reader_reference(runs, burst_beats, fifo_beats, ready, pop_draw, start_draw, p_pop):
    """Per clock ``(busy, ar.valid, addr, len)`` (addr, len None without a request) of the
    documented reader, for ``runs`` ``[(addr, beats)]`` started one after the other (each
    at the first clock it is not busy with ``start_draw < 0.5``), the arbiter's ``ready``
    and the consumer's pops (``pop_draw < p_pop`` while a beat is in the FIFO)."""
    B, step = burst_beats, burst_beats * DATA_WIDTH // 8
    reserved = remaining = cursor = 0
    busy, runs, trace = False, list(runs), []
    for t in range(len(ready)):
        valid = busy and reserved <= fifo_beats - B
        length = min(B, remaining)
        trace.append((int(busy), int(valid), cursor if valid else None,
                      length - 1 if valid else None))
        issued = valid and ready[t]
        pop = reserved > 0 and pop_draw[t] < p_pop
        reserved += (length if issued else 0) - int(pop)
        if not busy and runs and start_draw[t] < 0.5:
            cursor, remaining = runs.pop(0)
            busy = remaining != 0
        elif issued:
            cursor, remaining, busy = cursor + step, remaining - length, remaining > B
    return trace


def rtl_burst_reader(runs, burst_beats, fifo_beats, ready, pop_draw, start_draw, p_pop):
    """The block's trace (as :func:`reader_reference`) under the same inputs."""
    dut = BurstReader(data_width=DATA_WIDTH, addr_width=ADDR_WIDTH, burst_beats=burst_beats,
                      fifo_beats=fifo_beats, max_beats=max(b for _, b in runs) or 1)
    trace = []

    async def bench(ctx):
        pending, reserved = list(runs), 0
        for t in range(len(ready)):
            busy, valid = ctx.get(dut.busy), ctx.get(dut.ar.valid)
            addr, length = ctx.get(dut.ar.payload.addr), ctx.get(dut.ar.payload.len)
            trace.append((busy, valid, addr if valid else None, length if valid else None))
            pop = reserved > 0 and pop_draw[t] < p_pop
            start = not busy and pending and start_draw[t] < 0.5
            ctx.set(dut.ar.ready, int(ready[t]))
            ctx.set(dut.pop, int(pop))
            ctx.set(dut.start, int(bool(start)))
            if start:
                a, b = pending.pop(0)
                ctx.set(dut.addr, a)
                ctx.set(dut.beats, b)
            reserved += (length + 1 if valid and ready[t] else 0) - int(pop)
            await ctx.tick()

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    return trace


def draws(cycles, p_ready, seed):
    rng = np.random.default_rng(seed)
    return (rng.random(cycles) >= 1 - p_ready, rng.random(cycles), rng.random(cycles))


CASES = {
    # name: (burst_beats, fifo_beats, runs)
    "full_bursts": (4, 16, [(0x0000, 16), (0x0400, 8)]),
    "short_last_burst": (4, 8, [(0x0020, 13), (0x0100, 3), (0x0200, 1)]),
    "one_burst_of_credit": (8, 8, [(0x0040, 30)]),
    "single_beat_bursts": (1, 3, [(0x0008, 7), (0x0100, 2)]),
    "empty_run": (4, 8, [(0x0000, 0), (0x0060, 9)]),
    "long_bursts": (16, 32, [(0x0080, 50)]),
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("p_ready,p_pop", [(1.0, 1.0), (0.6, 0.5), (0.9, 0.15)])
def test_burst_reader_matches_reference(case, p_ready, p_pop):
    B, F, runs = CASES[case]
    cycles = 40 + 6 * sum(b for _, b in runs)
    ready, pop_draw, start_draw = draws(cycles, p_ready, seed=len(case))
    ref = reader_reference(runs, B, F, ready, pop_draw, start_draw, p_pop)
    assert rtl_burst_reader(runs, B, F, ready, pop_draw, start_draw, p_pop) == ref
    issued = [(a, n) for (_, v, a, n), r in zip(ref, ready) if v and r]
    assert issued == [q for a, b in runs for q in burst_requests(a, b, B)]
    assert not ref[-1][0]                                # every run was requested


def test_credit_limits_the_bursts_in_flight():
    """Without pops, the reader requests exactly fifo_beats // burst_beats bursts, then
    waits; each pop of a whole burst's beats lets one more go."""
    B, F, runs = 4, 12, [(0x0000, 40)]
    cycles = 60
    ready = np.ones(cycles, bool)
    start_draw = np.zeros(cycles)
    no_pop = np.ones(cycles)
    trace = rtl_burst_reader(runs, B, F, ready, no_pop, start_draw, 0.5)
    assert trace == reader_reference(runs, B, F, ready, no_pop, start_draw, 0.5)
    assert sum(v for _, v, _, _ in trace) == F // B and trace[-1][:2] == (1, 0)


@pytest.mark.parametrize("kwargs,message", [
    (dict(burst_beats=3, fifo_beats=6, max_beats=8),
     r"^burst_beats must be a power of two in \[1, 256\], not 3$"),
    (dict(burst_beats=4, fifo_beats=6, max_beats=8),
     r"^fifo_beats must be a positive multiple of burst_beats \(4\), not 6$"),
    (dict(burst_beats=4, fifo_beats=8, max_beats=0),
     r"^max_beats must be a positive integer, not 0$"),
])
def test_parameters_are_checked(kwargs, message):
    with pytest.raises(ValueError, match=message):
        BurstReader(data_width=DATA_WIDTH, addr_width=ADDR_WIDTH, **kwargs)
