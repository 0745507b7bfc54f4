"""BurstWriter against a reference of its contract, with a slow buffer, AW/W back-pressure
and late write responses.

:func:`writer_reference` gives what a run must become: full bursts of ``burst_beats``
beats and, after the final beat, the rest as one shorter burst, at consecutive
burst-aligned addresses; the W beats in order with ``last`` on each burst's final beat;
one ``complete`` per run.  The bench also checks the documented timing clock by clock:
``aw.valid`` exactly when a full burst waits (or, after the final beat, any rest) and
no burst's W beats are still to go (or its ``WLAST`` goes this clock); W beats only of
a granted burst; ``complete`` only after every write response of the run, and
``outstanding`` the bursts granted and not yet answered.
"""

import numpy as np
import pytest
from amaranth.sim import Simulator

from ridgeflow.hdl.memory.burst_writer import BurstWriter

DATA_WIDTH, ADDR_WIDTH = 32, 20
STRB_BITS = DATA_WIDTH // 8


def writer_reference(runs, burst_beats):
    """``(aws, ws, completes)``: ``[(addr, AxLEN)]``, ``[(data, strb, last)]`` and the
    number of ``complete`` pulses for ``runs`` ``[(addr, [(data, strb), ...])]``."""
    step = burst_beats * DATA_WIDTH // 8
    aws, ws = [], []
    for addr, beats in runs:
        for k in range(0, len(beats), burst_beats):
            burst = beats[k:k + burst_beats]
            aws.append((addr + (k // burst_beats) * step, len(burst) - 1))
            ws += [(d, s, int(i == len(burst) - 1)) for i, (d, s) in enumerate(burst)]
    return aws, ws, len(runs)


def rtl_burst_writer(runs, burst_beats, fifo_beats, stall, seed, b_delay=6):
    """``(aws, ws, completes, violations)`` of the block on ``runs``: the producer pushes
    each run's beats into a buffer of ``fifo_beats`` (one a clock at most, with gaps), the
    buffer offers them with gaps, AW and W are held with probability ``stall``, and each
    burst's write response comes 1..``b_delay`` clocks after its ``WLAST``."""
    dut = BurstWriter(data_width=DATA_WIDTH, addr_width=ADDR_WIDTH, burst_beats=burst_beats,
                      fifo_beats=fifo_beats)
    B = burst_beats
    rng = np.random.default_rng(seed)
    aws, ws, violations = [], [], []
    completes = []

    async def bench(ctx):
        buffer, shown = [], False          # the write buffer; its head offered
        pending = granted_beats = sent = 0
        flush, answers, outstanding = False, [], 0
        run, pushed_in_run, started = 0, 0, False
        answered_in_run = granted_in_run = 0
        cycle = 0
        while len(completes) < len(runs):
            cycle += 1
            if cycle > 200 + 40 * sum(len(b) for _, b in runs):
                violations.append("timeout")
                return
            # -- producer: start a run, then push its beats into the buffer ---------------
            start = not started and run < len(runs)
            push = last = False
            if start:
                ctx.set(dut.addr, runs[run][0])
                started, pushed_in_run = True, 0
            elif started and pushed_in_run < len(runs[run][1]) and \
                    len(buffer) < fifo_beats and rng.random() >= stall:
                buffer.append(runs[run][1][pushed_in_run])
                pushed_in_run += 1
                push, last = True, pushed_in_run == len(runs[run][1])
            ctx.set(dut.start, int(start))
            ctx.set(dut.pushed, int(push))
            ctx.set(dut.pushed_last, int(last))
            # -- the buffer's output: a beat pushed last clock or earlier, with gaps -------
            if not shown and len(buffer) > (1 if push else 0) and rng.random() >= stall:
                shown = True
            ctx.set(dut.beats.valid, int(shown))
            if shown:
                d, s = buffer[0]
                ctx.set(dut.beats.payload, d | s << DATA_WIDTH)
            aw_ready, w_ready = rng.random() >= stall, rng.random() >= stall
            ctx.set(dut.aw.ready, int(aw_ready))
            ctx.set(dut.w.ready, int(w_ready))
            # -- write responses ------------------------------------------------------------
            b = bool(answers) and answers[0] <= cycle
            if b:
                answers.pop(0)
            ctx.set(dut.b, int(b))
            # -- what the block shows this clock, against the contract ---------------------
            w_valid, w_last = ctx.get(dut.w.valid), ctx.get(dut.w.payload.last)
            aw_valid = ctx.get(dut.aw.valid)
            w_active = sent < granted_beats
            if w_valid and not w_active:
                violations.append(f"clock {cycle}: a W beat without a granted burst")
            if w_valid != (w_active and shown):
                violations.append(f"clock {cycle}: w.valid {w_valid} with the buffer "
                                  f"{'offering' if shown else 'empty'}")
            w_end = w_valid and w_ready and w_last
            want_aw = (not w_active or w_end) and (pending >= B or (flush and pending > 0))
            if aw_valid != want_aw:
                violations.append(f"clock {cycle}: aw.valid {aw_valid}, expected {want_aw}")
            if ctx.get(dut.outstanding) != outstanding:
                violations.append(f"clock {cycle}: outstanding {ctx.get(dut.outstanding)}, "
                                  f"expected {outstanding}")
            if ctx.get(dut.complete):
                if answered_in_run != granted_in_run or flush or pending or w_active:
                    violations.append(f"clock {cycle}: complete before the run is written")
                completes.append(cycle)
                run, started, answered_in_run, granted_in_run = run + 1, False, 0, 0
            # -- transfers ------------------------------------------------------------------
            if aw_valid and aw_ready:
                length = ctx.get(dut.aw.payload.len) + 1
                aws.append((ctx.get(dut.aw.payload.addr), length - 1))
                pending -= length
                granted_beats += length
                granted_in_run += 1
                outstanding += 1
                if flush and pending == 0:
                    flush = False
            if w_valid and w_ready:
                ws.append((ctx.get(dut.w.payload.data), ctx.get(dut.w.payload.strb), w_last))
                buffer.pop(0)
                shown = False
                sent += 1
                if w_last:
                    answers.append(cycle + 1 + int(rng.integers(0, b_delay)))
            if b:
                outstanding -= 1
                answered_in_run += 1
            if push:
                pending += 1
                flush = flush or last
            await ctx.tick()

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    return aws, ws, len(completes), violations


def run_beats(n, seed):
    rng = np.random.default_rng(seed)
    return [(int(rng.integers(0, 1 << DATA_WIDTH)), int(rng.integers(0, 1 << STRB_BITS)))
            for _ in range(n)]


CASES = {
    # name: (burst_beats, fifo_beats, [(addr, beats)])
    "full_bursts": (4, 8, [(0x0000, 16)]),
    "short_last_burst": (4, 8, [(0x0100, 11), (0x0400, 2)]),
    "one_beat_run": (8, 8, [(0x0040, 1), (0x0080, 9)]),
    "single_beat_bursts": (1, 2, [(0x0010, 5)]),
    "buffer_of_one_burst": (4, 4, [(0x0200, 14)]),
    "deep_buffer": (2, 16, [(0x0000, 7), (0x0020, 8), (0x0300, 3)]),
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("stall", [0.0, 0.3, 0.6])
def test_burst_writer_matches_reference(case, stall):
    B, F, sizes = CASES[case]
    runs = [(a, run_beats(n, seed=a + n)) for a, n in sizes]
    aws, ws, completes, violations = rtl_burst_writer(runs, B, F, stall, seed=len(case))
    assert violations == []
    assert (aws, ws, completes) == writer_reference(runs, B)


@pytest.mark.parametrize("kwargs,message", [
    (dict(burst_beats=6, fifo_beats=8), r"^burst_beats must be a power of two in \[1, 256\], not 6$"),
    (dict(burst_beats=8, fifo_beats=4),
     r"^fifo_beats must be an integer of at least burst_beats \(8\), not 4$"),
])
def test_parameters_are_checked(kwargs, message):
    with pytest.raises(ValueError, match=message):
        BurstWriter(data_width=DATA_WIDTH, addr_width=ADDR_WIDTH, **kwargs)
