"""StreamFork: every payload reaches every output, in order, under any back-pressure."""

import numpy as np
import pytest
from amaranth.sim import Simulator

from ridgeflow.hdl.stream.fork import StreamFork


@pytest.mark.parametrize("n", [1, 2, 3])
def test_every_output_gets_every_payload(n):
    dut = StreamFork(8, n)
    sent = list(range(1, 120))
    got = {k: [] for k in range(n)}
    rng = np.random.default_rng(n)

    async def source(ctx):
        for x in sent:
            ctx.set(dut.i.payload, x)
            ctx.set(dut.i.valid, 1)
            await ctx.tick().until(dut.i.ready)
            ctx.set(dut.i.valid, 0)
            if rng.random() < 0.3:
                await ctx.tick()

    def sink(k):
        o = dut.outputs()[k]

        async def run(ctx):
            while len(got[k]) < len(sent):
                ready = int(rng.random() < 0.6)
                ctx.set(o.ready, ready)
                _, _, valid, payload = await ctx.tick().sample(o.valid, o.payload)
                if valid and ready:
                    got[k].append(payload)
        return run

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(source, background=True)
    for k in range(n):
        sim.add_testbench(sink(k))
    sim.run()
    for k in range(n):
        assert got[k] == sent


def test_needs_an_output():
    with pytest.raises(ValueError, match="a fork needs at least one output, not 0"):
        StreamFork(8, 0)
