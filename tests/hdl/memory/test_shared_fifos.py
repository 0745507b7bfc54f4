"""SharedFIFOs / SharedWriteFront: every channel's words out in order, under any interleaving and pops."""

import random

import pytest
from amaranth.sim import Simulator

from ridgeflow.hdl.memory.shared_fifos import SharedFIFOs, SharedWriteFront


def run(channels, fifo_beats, beats_per_channel, *, pop_prob, seed, credit=True,
        extra=None, width=16, stages=2):
    """Send tagged beats (within the credits unless ``credit`` is False) and pop randomly.

    Returns (received per channel, overflow flag, clock count).
    """
    dut = SharedFIFOs(channels=channels, width=width, fifo_beats=fifo_beats, stages=stages)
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


@pytest.mark.parametrize("channels, fifo_beats, pop_prob, seed, stages", [
    (1, 4, 0.5, 1, 2), (3, 8, 0.3, 2, 2), (6, 16, 0.9, 3, 2), (8, 3, 0.6, 4, 2), (2, 1, 0.5, 5, 2),
    (1, 4, 0.7, 6, 1), (3, 32, 0.9, 7, 1), (3, 2, 0.2, 8, 1),
])
def test_words_come_out_in_order(channels, fifo_beats, pop_prob, seed, stages):
    got, state = run(channels, fifo_beats, 40, pop_prob=pop_prob, seed=seed, stages=stages)
    for c in range(channels):
        assert got[c] == [(c << 12) | k for k in range(40)], c
    assert state["overflow"] == 0


def test_one_channel_alone_streams_two_beats_in_three_clocks():
    """Two beats staged: a channel popping every clock gets two in a row, then waits one
    clock (the refill is issued when a place is free, not on the pop itself, which keeps
    ``ready`` out of the read address path)."""
    dut = SharedFIFOs(channels=4, width=8, fifo_beats=16)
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
    (dict(channels=0, width=8, fifo_beats=4), r"channels must be a positive integer, not 0"),
    (dict(channels=2, width=0, fifo_beats=4), r"width must be a positive integer, not 0"),
    (dict(channels=2, width=8, fifo_beats=0), r"fifo_beats must be a positive integer, not 0"),
    (dict(channels=2, width=8, fifo_beats=4, stages=3), r"stages must be 1 or 2, not 3"),
])
def test_parameters_are_checked(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SharedFIFOs(**kwargs)


def test_write_front_feeds_the_fifos_in_order():
    """Three producers with random gaps through the front: each one's words in order, and a
    producer waits only while another, lower-numbered one passes or its region is full."""
    from amaranth.hdl import Module
    from amaranth.lib import wiring
    m = Module()
    m.submodules.front = front = SharedWriteFront(channels=3, width=12)
    m.submodules.fifos = fifos = SharedFIFOs(channels=3, width=12, fifo_beats=4, stages=1)
    wiring.connect(m, front.o, fifos.w)
    m.d.comb += front.room.eq(fifos.room)
    rng = random.Random(11)
    sent = [[(c << 8) | k for k in range(30)] for c in range(3)]
    got = [[] for _ in range(3)]

    async def bench(ctx):
        todo = [list(x) for x in sent]
        for _ in range(2000):
            for c in range(3):
                offer = bool(todo[c]) and rng.random() < 0.5
                ctx.set(front.i[c].valid, offer)
                if offer:
                    ctx.set(front.i[c].payload, todo[c][0])
                ctx.set(fifos.o[c].ready, rng.random() < 0.6)
            await ctx.delay(1e-9)
            for c in range(3):
                if ctx.get(front.i[c].valid) and ctx.get(front.i[c].ready):
                    todo[c].pop(0)
                if ctx.get(fifos.o[c].valid) and ctx.get(fifos.o[c].ready):
                    got[c].append(ctx.get(fifos.o[c].payload))
            await ctx.tick()
            assert not ctx.get(fifos.overflow)
            if all(len(g) == 30 for g in got):
                break

    sim = Simulator(m)
    sim.add_clock(1e-6)
    sim.add_testbench(bench)
    sim.run()
    assert got == sent
