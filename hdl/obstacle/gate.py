"""Obstacle pipeline, input side: the gated least-squares sums of each row.

See :mod:`ridgeflow.hdl.obstacle.pipeline` for the pipeline and :class:`ridgeflow.golden.obstacle.model.IntegerObstacleModel`
for the contract.
"""

from amaranth.hdl import Module, Mux, Signal, signed, unsigned
from amaranth.lib import data, stream, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.arith.fixed import round_shift, saturate
from ridgeflow.hdl.stream.pixel import pixel_signature

__all__ = ["RowGate", "obstacle_input_layout", "stored_pixel_layout", "gate_params_layout",
           "row_sums_layout"]


def obstacle_input_layout():
    """The obstacle pipeline's input pixel: the flow core's ``v`` (s4.8 in 16 bits) and valid."""
    return data.StructLayout({"v": signed(16), "valid": 1})


def stored_pixel_layout(v_bits):
    """A pixel waiting for its row's results: ``v`` saturated to ``v_bits``, valid, frame flags."""
    return data.StructLayout({"v": signed(v_bits), "ok": 1, "sof": 1, "eol": 1})


def gate_params_layout(w):
    """The gate of one row (from the row solver): prior ``p``, slope ``bp``, the
    inlier bounds on ``16 e`` (``lo``, ``hi``) and ``rot0 = bp * X_0``."""
    return data.StructLayout({
        "p": signed(w["P"]), "bp": signed(w["B"]), "lo": signed(w["gate"]),
        "hi": signed(w["gate"]), "rot0": signed(w["rot"]),
    })


def row_sums_layout(w):
    """The sums of one row (to the row solver): inliers ``n, sx, sxx, sv, sxv``, all
    valid pixels ``na, sxa, sva`` and the prior ``p`` the gate used."""
    return data.StructLayout({
        "n": unsigned(w["n"]), "sx": signed(w["SX"]), "sxx": unsigned(w["SXX"]),
        "sv": signed(w["SV"]), "sxv": signed(w["SXV"]),
        "na": unsigned(w["n"]), "sxa": signed(w["SX"]), "sva": signed(w["SV"]),
        "p": signed(w["P"]),
    })


class RowGate(wiring.Component):
    """Gate each pixel against its row's prior and accumulate the row's sums.

    Per pixel ``(V, ok)`` of row ``j`` (``V`` = ``v`` saturated to s12, column
    ``X = 2 i - C2`` in half pixels): ``e = V - P - round_shift(Bp X, 13)``;
    an inlier is a valid pixel with ``lo <= 16 e <= hi``.  The row's sums
    over the inliers (``n, SX, SXX, SV, SXV``), over all valid pixels
    (``na, SXa, SVa``) go to ``sums`` at the end of the row.  ``Bp X`` and
    ``X^2`` are stepped (``+2 Bp``, ``+4X+4``) from the row's ``rot0`` and
    ``X_0^2``: the only per-pixel multiply is ``X V`` (12 x 12 bits).

    Every pixel also goes to ``pix`` (``stored_pixel_layout``), where it waits
    for its row's results.  A row's first pixel is taken only when the row's
    gate is in ``params``; any pixel only when ``pix`` is ready.

    Latency: the sums of a row leave 5 clocks after its last pixel.
    Throughput: one pixel per clock while ``params`` and ``pix`` keep up.
    ``sums`` is written without back-pressure: the pipeline guarantees room
    (``overflow`` goes high, sticky, if not).

    Members
    -------
    i : In(pixel_signature(obstacle_input_layout()))
    params : In(stream.Signature(gate_params_layout(w)))
    pix : Out(stream.Signature(stored_pixel_layout(v_bits)))
    sums : Out(stream.Signature(row_sums_layout(w)))
    overflow : Out(1)
    """

    def __init__(self, widths, x0, v_bits=12):
        self.w, self.x0, self.v_bits = widths, x0, v_bits
        super().__init__({
            "i": In(pixel_signature(obstacle_input_layout())),
            "params": In(stream.Signature(gate_params_layout(widths))),
            "pix": Out(stream.Signature(stored_pixel_layout(v_bits))),
            "sums": Out(stream.Signature(row_sums_layout(widths))),
            "overflow": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        w, x0 = self.w, self.x0
        p_in = self.i.payload
        prm = self.params.payload

        in_row = Signal()                     # the row's gate is loaded
        take = Signal()
        m.d.comb += [
            take.eq(self.i.valid & self.pix.ready & (in_row | self.params.valid)),
            self.i.ready.eq(self.pix.ready & (in_row | self.params.valid)),
            self.params.ready.eq(take & ~in_row),
        ]
        v_sat = saturate(p_in.data.v, self.v_bits)
        m.d.comb += [
            self.pix.valid.eq(take),
            self.pix.payload.v.eq(v_sat), self.pix.payload.ok.eq(p_in.data.valid),
            self.pix.payload.sof.eq(p_in.sof), self.pix.payload.eol.eq(p_in.eol),
        ]

        # Row registers and steppers.
        P = Signal(signed(w["P"]))
        bp = Signal(signed(w["B"]))
        lo = Signal(signed(w["gate"]))
        hi = Signal(signed(w["gate"]))
        rot = Signal(signed(w["rot"]))
        X = Signal(signed(w["X"]))
        XX = Signal(unsigned(w["XX"]))
        cur_rot = Mux(in_row, rot, prm.rot0)
        cur_bp = Mux(in_row, bp, prm.bp)
        cur_X = Mux(in_row, X, x0)
        cur_XX = Mux(in_row, XX, x0 * x0)
        with m.If(take):
            m.d.sync += [rot.eq(cur_rot + (cur_bp << 1)), X.eq(cur_X + 2),
                         XX.eq(cur_XX + (cur_X << 2) + 4), in_row.eq(~p_in.eol)]
            with m.If(~in_row):
                m.d.sync += [P.eq(prm.p), bp.eq(prm.bp), lo.eq(prm.lo), hi.eq(prm.hi)]

        # Stage 1: the pixel, the row's prior and gate, and the rounded rotation.
        s0 = Signal(); s0_v = Signal(signed(self.v_bits)); s0_ok = Signal(); s0_eol = Signal()
        s0_X = Signal.like(X); s0_XX = Signal.like(XX)
        s0_rot = Signal(signed(w["rot"] - 12)); s0_lo = Signal.like(lo); s0_hi = Signal.like(hi)
        s0_p = Signal.like(P)
        m.d.sync += s0.eq(take)
        with m.If(take):
            m.d.sync += [
                s0_v.eq(v_sat), s0_ok.eq(p_in.data.valid), s0_eol.eq(p_in.eol),
                s0_X.eq(cur_X), s0_XX.eq(cur_XX), s0_rot.eq(round_shift(cur_rot, 13)),
                s0_lo.eq(Mux(in_row, lo, prm.lo)), s0_hi.eq(Mux(in_row, hi, prm.hi)),
                s0_p.eq(Mux(in_row, P, prm.p)),
            ]
        # Stage 2: residual against the prior.
        s1 = Signal(); s1_v = Signal(signed(self.v_bits)); s1_ok = Signal(); s1_eol = Signal()
        s1_X = Signal.like(X); s1_XX = Signal.like(XX)
        s1_e = Signal(signed(w["e"])); s1_lo = Signal.like(lo); s1_hi = Signal.like(hi)
        s1_p = Signal.like(P)
        m.d.sync += s1.eq(s0)
        with m.If(s0):
            m.d.sync += [
                s1_v.eq(s0_v), s1_ok.eq(s0_ok), s1_eol.eq(s0_eol),
                s1_X.eq(s0_X), s1_XX.eq(s0_XX), s1_e.eq(s0_v - s0_p - s0_rot),
                s1_lo.eq(s0_lo), s1_hi.eq(s0_hi), s1_p.eq(s0_p),
            ]
        # Stage 3: inlier decision and the product X V.
        s2 = Signal(); s2_in = Signal(); s2_ok = Signal(); s2_eol = Signal()
        s2_v = Signal.like(s1_v); s2_X = Signal.like(X); s2_XX = Signal.like(XX)
        s2_xv = Signal(signed(w["X"] + self.v_bits)); s2_p = Signal.like(P)
        e16 = s1_e << 4
        inlier = s1_ok & (e16 >= s1_lo) & (e16 <= s1_hi)
        m.d.sync += [
            s2.eq(s1), s2_in.eq(inlier), s2_ok.eq(s1_ok),
            s2_eol.eq(s1_eol), s2_v.eq(s1_v), s2_X.eq(s1_X), s2_XX.eq(s1_XX),
            s2_xv.eq(s1_X * s1_v), s2_p.eq(s1_p),
        ]
        # Stage 4: the row's sums (restart after an end of line).
        acc = data.Signal(row_sums_layout(w))
        first = Signal(init=1)
        with m.If(s2):
            m.d.sync += first.eq(s2_eol)
            for name, term, cond in (
                    ("n", 1, s2_in), ("sx", s2_X, s2_in), ("sxx", s2_XX, s2_in),
                    ("sv", s2_v, s2_in), ("sxv", s2_xv, s2_in),
                    ("na", 1, s2_ok), ("sxa", s2_X, s2_ok), ("sva", s2_v, s2_ok)):
                field = getattr(acc, name)
                add = Mux(cond, term, 0)
                m.d.sync += field.eq(Mux(first, add, field + add))
            m.d.sync += acc.p.eq(s2_p)
        # Stage 5: hand the sums over.
        push = Signal()
        m.d.sync += push.eq(s2 & s2_eol)
        m.d.comb += [self.sums.valid.eq(push), self.sums.payload.eq(acc)]
        with m.If(push & ~self.sums.ready):
            m.d.sync += self.overflow.eq(1)
        return m
