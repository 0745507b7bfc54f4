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
    (``max_width * max_height`` words: 38 RAMB16 at 640x480 for a vote over 3 frames),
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

    Pipeline: input skid buffer; on chip the memory read, registered once more
    (the block RAM's output goes straight into a register, for routed timing), the vote
    and the history's write-back behind that register; external: a register
    holding the stored bits; then the output register.  Clock enable ``ce =
    ~o.valid | o.ready``.  Latency: 4 clocks on chip, 3 external.  Throughput:
    one pixel per clock.  On chip a pixel's history word is written back two
    clocks of ``ce`` after it was read, so the next read of the same word must
    come later: frames of at least 3 pixels (the obstacle pipeline's are at
    least 8 x 3).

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
        if history == "onchip" and frames > 1 and max_width * max_height < 3:
            raise ValueError(f"an on-chip history needs frames of at least 3 pixels, not "
                             f"{max_width}x{max_height}")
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
        s1_sof = Signal(); s1_eol = Signal()
        with m.If(ce):
            m.d.sync += s1.eq(skid.o.valid)
        with m.If(take):
            m.d.sync += [s1_pay.eq(cur), s1_sof.eq(sof), s1_eol.eq(eol)]
        if external:
            # The stored frames' bits come with the pixel: old[s] is frame f-1-s.
            old = Signal(max(held, 1))
            with m.If(take):
                m.d.sync += old.eq(Cat(*(skid.o.payload.data[N - 2 - s].maj
                                         for s in range(held))))
            v, v_pay, v_sof, v_eol = s1, s1_pay, s1_sof, s1_eol
            v_seen, v_rk = seen, rk
        elif held:
            # Stage 1: the word read; stage 2: registered, the vote, and the word
            # shifted by one frame written back at the pixel's address.  The next read
            # of that address is a frame later (>= 3 pixels), after the write.
            cnt = Signal(range(depth))
            addr = Mux(sof, 0, cnt)
            s1_addr = Signal.like(cnt)
            s2_addr = Signal.like(cnt)
            # No read of a word comes on the clock of its write (above): Yosys need not
            # emulate a read-write collision behind the block RAM (no_rw_check).
            m.submodules.mem = mem = Memory(shape=held, depth=depth, init=[],
                                            attrs={"no_rw_check": 1})
            rd = mem.read_port(transparent_for=())
            wr = mem.write_port()
            m.d.comb += [rd.en.eq(ce), rd.addr.eq(addr)]
            old = Signal(held)
            v = Signal(); v_pay = Signal(majority_layout())
            v_sof = Signal(); v_eol = Signal()
            # The frames' flags as they were when the pixel left stage 1 (a next
            # frame's first pixel updates them while this one is in stage 2).
            v_seen = Signal.like(seen); v_rk = Signal.like(rk)
            with m.If(take):
                m.d.sync += [cnt.eq(addr + 1), s1_addr.eq(addr)]
            with m.If(ce):
                m.d.sync += [v.eq(s1), v_pay.eq(s1_pay), v_sof.eq(s1_sof), v_eol.eq(s1_eol),
                             s2_addr.eq(s1_addr), old.eq(rd.data), v_seen.eq(seen),
                             v_rk.eq(rk)]
            m.d.comb += [wr.en.eq(ce & v), wr.addr.eq(s2_addr),
                         wr.data.eq(Cat(v_pay.maj, old[:held - 1]) if held > 1 else v_pay.maj)]
        else:
            v, v_pay, v_sof, v_eol = s1, s1_pay, s1_sof, s1_eol
        with m.If(take):
            with m.If(sof):
                m.d.sync += [started.eq(1), rk_frame.eq(~cur.floor & cur.row_ok)]
                if held:
                    with m.If(started):
                        m.d.sync += [seen.eq(Cat(1, seen[:held - 1])),
                                     rk.eq(Cat(rk_frame, rk[:held - 1]))]
            with m.Elif(~cur.floor):
                m.d.sync += rk_frame.eq(cur.row_ok)
        # The vote (stage 1 external, stage 2 on chip).
        if held:
            votes = v_pay.maj + sum(old[s] & v_seen[s] for s in range(held))
            ok_floor = 1 + sum(v_seen[s] for s in range(held))
            ok_sky = v_pay.row_ok + sum(v_seen[s] & v_rk[s] for s in range(held))
        else:
            votes = v_pay.maj
            ok_floor = Const(1)
            ok_sky = v_pay.row_ok
        n_ok = Mux(v_pay.floor, ok_floor, ok_sky)
        need = Mux(n_ok < k, n_ok, k)
        obstacle = (votes >= Mux(need > 0, need, 1)) & (need > 0) & v_pay.valid
        with m.If(ce):
            m.d.sync += [
                self.o.valid.eq(v),
                self.o.payload.data.obstacle.eq(obstacle),
                self.o.payload.data.valid.eq(v_pay.valid),
                self.o.payload.sof.eq(v_sof), self.o.payload.eol.eq(v_eol),
            ]
        return m
