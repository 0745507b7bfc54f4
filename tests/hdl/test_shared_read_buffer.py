"""SharedReadBuffer: every channel's beats out in order, under any interleaving and pops."""

import random

import pytest
from amaranth.sim import Simulator

from hdl.shared_read_buffer import SharedReadBuffer


def run(channels, fifo_beats, beats_per_channel, *, pop_prob, seed, credit=True,
        extra=None, width=16):
    """Send tagged beats (within the credits unless ``credit`` is False) and pop randomly.

    Returns (received per channel, overflow flag, clock count).
    """
    dut = SharedReadBuffer(channels=channels, data_width=width, fifo_beats=fifo_beats)
    rng = random.Random(seed)
    todo = [[(c << 12) | k for k in range(beats_per_channel)] for c in range(channels)]
    got = [[] for _ in range(channels)]
    state = {"overflow": 0, "cycles": 0}

    async def bench(ctx):
        outstanding = [0] * channels      # sent and not popped (the reader's credits)
        for cycle in range(200 * channels * beats_per_channel + 200):
            # Input: a random channel with credit left (or any, without credits).
            ready = [c for c in range(channels) if todo[c]
                     and (not credit or outstanding[c] < fifo_beats)]
            send = ready and rng.random() < 0.8
            if send:
                c = rng.choice(ready)
                ctx.set(dut.w.valid, 1)
                ctx.set(dut.w.payload.channel, c)
                ctx.set(dut.w.payload.data, todo[c].pop(0))
                outstanding[c] += 1
            else:
                ctx.set(dut.w.valid, 0)
            pops = [rng.random() < pop_prob for _ in range(channels)]
            for c in range(channels):
                ctx.set(dut.o[c].ready, pops[c])
            await ctx.delay(1e-9)
            for c in range(channels):
                if pops[c] and ctx.get(dut.o[c].valid):
                    got[c].append(ctx.get(dut.o[c].payload))
                    outstanding[c] -= 1
            await ctx.tick()
            state["overflow"] |= ctx.get(dut.overflow)
            if extra is not None and cycle == extra[0]:
                ctx.set(dut.clear, 1)
                await ctx.tick()
                ctx.set(dut.clear, 0)
                state["overflow_after_clear"] = ctx.get(dut.overflow)
            if all(not t for t in todo) and all(len(g) == beats_per_channel for g in got):
                state["cycles"] = cycle
                break

    sim = Simulator(dut)
    sim.add_clock(1e-6)
    sim.add_testbench(bench)
    sim.run()
    return got, state


@pytest.mark.parametrize("channels, fifo_beats, pop_prob, seed", [
    (1, 4, 0.5, 1), (3, 8, 0.3, 2), (6, 16, 0.9, 3), (8, 3, 0.6, 4), (2, 1, 0.5, 5),
])
def test_beats_come_out_in_order(channels, fifo_beats, pop_prob, seed):
    got, state = run(channels, fifo_beats, 40, pop_prob=pop_prob, seed=seed)
    for c in range(channels):
        assert got[c] == [(c << 12) | k for k in range(40)], c
    assert state["overflow"] == 0


def test_one_channel_alone_streams_two_beats_in_three_clocks():
    """Two beats staged: a channel popping every clock gets two in a row, then waits one
    clock (the refill is issued when a place is free, not on the pop itself, which keeps
    ``ready`` out of the read address path)."""
    dut = SharedReadBuffer(channels=4, data_width=8, fifo_beats=16)
    out = []

    async def bench(ctx):
        for k in range(16):
            ctx.set(dut.w.valid, 1)
            ctx.set(dut.w.payload.channel, 2)
            ctx.set(dut.w.payload.data, k)
            await ctx.tick()
        ctx.set(dut.w.valid, 0)
        for _ in range(4):
            await ctx.tick()
        ctx.set(dut.o[2].ready, 1)
        for _ in range(16):
            await ctx.delay(1e-9)
            out.append(ctx.get(dut.o[2].payload) if ctx.get(dut.o[2].valid) else None)
            await ctx.tick()

    sim = Simulator(dut)
    sim.add_clock(1e-6)
    sim.add_testbench(bench)
    sim.run()
    expected = []
    for k in range(16):
        expected.append(k)
        if k % 2 == 1:
            expected.append(None)
    assert out == expected[:16]


def test_overflow_is_flagged_and_cleared():
    got, state = run(2, 4, 30, pop_prob=0.0, seed=7, credit=False, extra=(60,))
    assert state["overflow"] == 1
    assert state["overflow_after_clear"] == 0


@pytest.mark.parametrize("kwargs, message", [
    (dict(channels=0, data_width=8, fifo_beats=4), r"channels must be a positive integer, not 0"),
    (dict(channels=2, data_width=0, fifo_beats=4), r"data_width must be a positive integer, not 0"),
    (dict(channels=2, data_width=8, fifo_beats=0), r"fifo_beats must be a positive integer, not 0"),
])
def test_parameters_are_checked(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SharedReadBuffer(**kwargs)
