"""The stream test support (ridgeflow.sim.harness.pysim_stream) catches broken blocks."""

import pytest
from amaranth.hdl import Module, Signal, unsigned
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.sim.harness.pysim_stream import frames_to_payloads, payloads_to_frames, run_stream


class Doubler(wiring.Component):
    """Emits every payload twice (a broken block)."""
    i: In(stream.Signature(unsigned(8)))
    o: Out(stream.Signature(unsigned(8)))

    def elaborate(self, platform):
        m = Module()
        second = Signal()
        m.d.comb += [self.o.payload.eq(self.i.payload), self.o.valid.eq(self.i.valid),
                     self.i.ready.eq(self.o.ready & second)]
        with m.If(self.o.valid & self.o.ready):
            m.d.sync += second.eq(~second)
        return m


class Flaky(wiring.Component):
    """Drops valid while back-pressured (breaks the stream rules)."""
    i: In(stream.Signature(unsigned(8)))
    o: Out(stream.Signature(unsigned(8)))

    def elaborate(self, platform):
        m = Module()
        toggle = Signal()
        m.d.sync += toggle.eq(~toggle)
        m.d.comb += [self.o.payload.eq(self.i.payload), self.o.valid.eq(self.i.valid & toggle),
                     self.i.ready.eq(self.o.ready & toggle)]
        return m


def test_extra_output_detected():
    with pytest.raises(AssertionError, match="unexpected output"):
        run_stream(Doubler(), [1, 2, 3], 3)


def test_missing_output_detected():
    with pytest.raises(TimeoutError, match="only 6 of 7 payloads"):
        run_stream(Doubler(), [1, 2, 3], 7, timeout=200)


def test_rule_violation_detected():
    with pytest.raises(AssertionError, match="valid dropped without a transfer"):
        run_stream(Flaky(), list(range(20)), 20, stall_out=0.5, seed=1)


def test_frames_round_trip():
    frames = [[[1, 2, 3], [4, 5, 6]], [[7]]]
    payloads, sideband = frames_to_payloads(frames)
    assert [p["sof"] for p in payloads] == [1, 0, 0, 0, 0, 0, 1]
    assert [p["eol"] for p in payloads] == [0, 0, 1, 0, 0, 1, 1]
    assert payloads_to_frames(payloads) == frames
    with pytest.raises(ValueError, match="the first payload has no sof"):
        payloads_to_frames(payloads[1:])
    with pytest.raises(ValueError, match="the last row has no eol"):
        payloads_to_frames(payloads[:-2])
    with pytest.raises(ValueError, match=r"row of 2 pixels in a frame 3 wide at payload 4"):
        payloads_to_frames(payloads[:3] + payloads[4:])
