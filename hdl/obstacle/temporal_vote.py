"""k-of-N temporal vote over the last N binary frames (history on chip or in external memory)."""

from amaranth.hdl import Cat, Const, Module, Mux, Signal
from amaranth.lib import data, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.memory.frame_store import stored_layout
from ridgeflow.hdl.stream.line_buffer import check_dimension
from ridgeflow.hdl.stream.pixel import pixel_layout, pixel_signature
from ridgeflow.hdl.stream.skid_buffer import SkidBuffer
from ridgeflow.hdl.obstacle.spatial_majority import majority_layout

__all__ = ["TemporalVote", "mask_layout"]


def mask_layout():
    """The obstacle mask pixel: ``obstacle`` (already 0 where not ``valid``) and ``valid``."""
    return data.StructLayout({"obstacle": 1, "valid": 1})


class TemporalVote(wiring.Component):
    """The temporal part of :class:`ridgeflow.golden.obstacle.model._Smoother`.

    A pixel is obstacle when at least ``need`` of the majority bits of this
    frame and the ``frames - 1`` before it are set, with ``need = min(k,
    frames ok)``: the frames held so far (start-up) for a floor row; for a row
    without floor only those in which a ``rho`` was known (``row_ok``; one
    flag bit per stored frame); never when that count is 0.  The result is
    ANDed with ``valid``.

    History ``"onchip"``: a memory of ``frames - 1`` bits per pixel
    (``max_width * max_height`` words: 38 RAMB16 at 640x480 for 2 of 3),
    read and rewritten once per pixel (the history shifts by one frame).
    Pixels are addressed in arrival order from each start of frame, so every
    frame must have the same size.

    History ``"external"``: no memory; the input is the majority stream of an
    external frame store (:class:`~ridgeflow.hdl.memory.axi_frame_store.ExternalFrameStores`,
    ``hist_depth = frames - 1``) that keeps the last ``frames - 1`` majority
    frames: ``i.payload.data[frames - 1]`` the current pixel,
    ``data[frames - 2]`` the same pixel one frame before, ... ``data[0]``
    ``frames - 1`` before (of those only ``maj`` is used).  The store feeds
    its own input, the pipeline's majority stream.  The first frames read
    what the memory held; the vote counts a stored frame only once it has
    been seen (as on chip), so the output is the same.

    Pipeline: input skid buffer, the memory read (or a register), the output
    register; clock enable ``ce = ~o.valid | o.ready``.  Latency: 3 clocks.
    Throughput: one pixel per clock.

    Members
    -------
    i : In(pixel_signature(majority_layout()))
        With ``history="external"``: ``In(pixel_signature(stored_layout(
        majority_layout(), frames - 1)))``.
    o : Out(pixel_signature(mask_layout()))
    """

    def __init__(self, frames, k, max_width, max_height, history="onchip"):
        if not isinstance(frames, int) or frames < 1:
            raise ValueError(f"temporal frames must be a positive integer, not {frames!r}")
        if not isinstance(k, int) or not 1 <= k <= frames:
            raise ValueError(f"temporal k must be in 1..{frames}, not {k!r}")
        check_dimension("max_width", max_width)
        check_dimension("max_height", max_height)
        if history not in ("onchip", "external"):
            raise ValueError(f"history must be 'onchip' or 'external', not {history!r}")
        if history == "external" and frames < 2:
            raise ValueError("an external history needs at least 2 temporal frames")
        self.frames, self.k, self.history = frames, k, history
        self.max_width, self.max_height = max_width, max_height
        super().__init__({
            "i": In(pixel_signature(self.input_layout)),
            "o": Out(pixel_signature(mask_layout())),
        })

    @property
    def input_layout(self):
        """The pixel data of ``i``."""
        if self.history == "external":
            return stored_layout(majority_layout(), self.frames - 1)
        return majority_layout()

    def elaborate(self, platform):
        m = Module()
        N, k = self.frames, self.k
        depth = self.max_width * self.max_height
        external = self.history == "external"
        m.submodules.skid = skid = SkidBuffer(pixel_layout(self.input_layout))
        wiring.connect(m, wiring.flipped(self.i), skid.i)
        ce = Signal()
        m.d.comb += [ce.eq(~self.o.valid | self.o.ready), skid.o.ready.eq(ce)]
        sof, eol = skid.o.payload.sof, skid.o.payload.eol
        cur = skid.o.payload.data[N - 1] if external else skid.o.payload.data
        take = ce & skid.o.valid

        held = N - 1                              # stored frames
        seen = Signal(max(held, 1))               # slot s holds frame f-1-s
        rk = Signal(max(held, 1))                 # ... in which a rho was known
        rk_frame = Signal()                       # this frame's: a row without floor's row_ok
        started = Signal()

        s1 = Signal()
        s1_pay = Signal(majority_layout())
        if external:
            # The stored frames' bits come with the pixel: old[s] is frame f-1-s.
            old = Signal(max(held, 1))
            with m.If(take):
                m.d.sync += old.eq(Cat(*(skid.o.payload.data[N - 2 - s].maj
                                         for s in range(held))))
        elif held:
            cnt = Signal(range(depth))
            addr = Mux(sof, 0, cnt)
            s1_addr = Signal.like(cnt)
            m.submodules.mem = mem = Memory(shape=held, depth=depth, init=[])
            rd = mem.read_port(transparent_for=())
            wr = mem.write_port()
            m.d.comb += [rd.en.eq(ce), rd.addr.eq(addr)]
            old = rd.data
            with m.If(take):
                m.d.sync += [cnt.eq(addr + 1), s1_addr.eq(addr)]
            m.d.comb += [wr.en.eq(ce & s1), wr.addr.eq(s1_addr),
                         wr.data.eq(Cat(s1_pay.maj, old[:held - 1]) if held > 1 else s1_pay.maj)]
        with m.If(ce):
            m.d.sync += s1.eq(skid.o.valid)
        with m.If(take):
            m.d.sync += s1_pay.eq(cur)
            with m.If(sof):
                m.d.sync += [started.eq(1), rk_frame.eq(~cur.floor & cur.row_ok)]
                if held:
                    with m.If(started):
                        m.d.sync += [seen.eq(Cat(1, seen[:held - 1])),
                                     rk.eq(Cat(rk_frame, rk[:held - 1]))]
            with m.Elif(~cur.floor):
                m.d.sync += rk_frame.eq(cur.row_ok)
        # Stage 1: the vote.
        s1_sof = Signal(); s1_eol = Signal()
        with m.If(take):
            m.d.sync += [s1_sof.eq(sof), s1_eol.eq(eol)]
        if held:
            votes = s1_pay.maj + sum(old[s] & seen[s] for s in range(held))
            ok_floor = 1 + sum(seen[s] for s in range(held))
            ok_sky = s1_pay.row_ok + sum(seen[s] & rk[s] for s in range(held))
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
