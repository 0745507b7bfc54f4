"""k-of-N temporal vote over the last N binary frames, one bit per pixel and frame on chip."""

from amaranth.hdl import Cat, Const, Module, Mux, Signal
from amaranth.lib import data, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from .line_buffer import check_dimension
from .pixel import pixel_layout, pixel_signature
from .skid_buffer import SkidBuffer
from .spatial_majority import majority_layout

__all__ = ["TemporalVote", "mask_layout"]


def mask_layout():
    """The obstacle mask pixel: ``obstacle`` (already 0 where not ``valid``) and ``valid``."""
    return data.StructLayout({"obstacle": 1, "valid": 1})


class TemporalVote(wiring.Component):
    """The temporal part of :class:`golden.obstacle._Smoother`.

    A pixel is obstacle when at least ``need`` of the majority bits of this
    frame and the ``frames - 1`` before it are set, with ``need = min(k,
    frames ok)``: the frames held so far (start-up) for a floor row; for a row
    without floor only those in which a ``rho`` was known (``row_ok``; one
    flag bit per stored frame); never when that count is 0.  The result is
    ANDed with ``valid``.

    Memory: ``frames - 1`` bits per pixel (``max_width * max_height`` words),
    read and rewritten once per pixel (the history shifts by one frame).
    Pixels are addressed in arrival order from each start of frame, so every
    frame must have the same size.

    Pipeline: input skid buffer, the memory read, the output register; clock
    enable ``ce = ~o.valid | o.ready``.  Latency: 3 clocks.  Throughput: one
    pixel per clock.

    Members
    -------
    i : In(pixel_signature(majority_layout()))
    o : Out(pixel_signature(mask_layout()))
    """

    def __init__(self, frames, k, max_width, max_height):
        if not isinstance(frames, int) or frames < 1:
            raise ValueError(f"temporal frames must be a positive integer, not {frames!r}")
        if not isinstance(k, int) or not 1 <= k <= frames:
            raise ValueError(f"temporal k must be in 1..{frames}, not {k!r}")
        check_dimension("max_width", max_width)
        check_dimension("max_height", max_height)
        self.frames, self.k = frames, k
        self.max_width, self.max_height = max_width, max_height
        super().__init__({
            "i": In(pixel_signature(majority_layout())),
            "o": Out(pixel_signature(mask_layout())),
        })

    def elaborate(self, platform):
        m = Module()
        N, k = self.frames, self.k
        depth = self.max_width * self.max_height
        m.submodules.skid = skid = SkidBuffer(pixel_layout(majority_layout()))
        wiring.connect(m, wiring.flipped(self.i), skid.i)
        ce = Signal()
        m.d.comb += [ce.eq(~self.o.valid | self.o.ready), skid.o.ready.eq(ce)]
        p = skid.o.payload
        take = ce & skid.o.valid

        held = N - 1                              # stored frames
        seen = Signal(max(held, 1))               # slot s holds frame f-1-s
        rk = Signal(max(held, 1))                 # ... in which a rho was known
        rk_frame = Signal()                       # this frame's: a row without floor's row_ok
        started = Signal()
        cnt = Signal(range(depth))
        addr = Mux(p.sof, 0, cnt)

        s1 = Signal(); s1_addr = Signal.like(cnt)
        s1_pay = Signal(majority_layout())
        if held:
            m.submodules.mem = mem = Memory(shape=held, depth=depth, init=[])
            rd = mem.read_port(transparent_for=())
            wr = mem.write_port()
            m.d.comb += [rd.en.eq(ce), rd.addr.eq(addr)]
        with m.If(ce):
            m.d.sync += s1.eq(skid.o.valid)
        with m.If(take):
            m.d.sync += [cnt.eq(addr + 1), s1_addr.eq(addr), s1_pay.eq(p.data)]
            with m.If(p.sof):
                m.d.sync += [started.eq(1), rk_frame.eq(~p.data.floor & p.data.row_ok)]
                if held:
                    with m.If(started):
                        m.d.sync += [seen.eq(Cat(1, seen[:held - 1])),
                                     rk.eq(Cat(rk_frame, rk[:held - 1]))]
            with m.Elif(~p.data.floor):
                m.d.sync += rk_frame.eq(p.data.row_ok)
        # Stage 1: the vote.
        s1_sof = Signal(); s1_eol = Signal()
        with m.If(take):
            m.d.sync += [s1_sof.eq(p.sof), s1_eol.eq(p.eol)]
        if held:
            old = rd.data
            votes = s1_pay.maj + sum(old[s] & seen[s] for s in range(held))
            ok_floor = 1 + sum(seen[s] for s in range(held))
            ok_sky = s1_pay.row_ok + sum(seen[s] & rk[s] for s in range(held))
            m.d.comb += [wr.en.eq(ce & s1), wr.addr.eq(s1_addr),
                         wr.data.eq(Cat(s1_pay.maj, old[:held - 1]) if held > 1 else s1_pay.maj)]
        else:
            votes = s1_pay.maj
            ok_floor = Const(1)
            ok_sky = s1_pay.row_ok
        n_ok = Mux(s1_pay.floor, ok_floor, ok_sky)
        need = Mux(n_ok < k, n_ok, k)
        obstacle = (votes >= Mux(need > 0, need, 1)) & (need > 0) & s1_pay.valid
        with m.If(ce):
            m.d.sync += [
                self.o.valid.eq(s1),
                self.o.payload.data.obstacle.eq(obstacle),
                self.o.payload.data.valid.eq(s1_pay.valid),
                self.o.payload.sof.eq(s1_sof), self.o.payload.eol.eq(s1_eol),
            ]
        return m
