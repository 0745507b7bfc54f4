"""Obstacle pipeline, output side: de-rotation, de-translation, normalisation, threshold."""

from amaranth.hdl import Module, Mux, Signal, signed, unsigned
from amaranth.lib import data, stream, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.arith.fixed import round_shift
from ridgeflow.hdl.obstacle.gate import stored_pixel_layout
from ridgeflow.hdl.obstacle.solver import (MODE_FLOOR, MODE_NO_FLOOR, MODE_NONE, residual_noise_layout,
                                          row_results_layout)
from ridgeflow.hdl.stream.pixel import pixel_signature

__all__ = ["ResidualThreshold", "candidate_layout"]


def candidate_layout():
    """A thresholded pixel: candidate, valid, whether its row could detect
    (``row_ok``) and whether it has floor (``floor``)."""
    return data.StructLayout({"cand": 1, "valid": 1, "row_ok": 1, "floor": 1})


class ResidualThreshold(wiring.Component):
    """Candidates of a row once its results are known.

    Per pixel of a floor row: ``r = V - off - round_shift(beta X, 13)``,
    candidate ``en and valid and 2 r > D``; of a row without floor
    (``r = V - round_shift(beta X, 13)``): with ``sky_fit`` (its own fit),
    candidate ``en and valid and -2 r > D`` (obstacles rise above the
    horizon); without (``beta`` from the previous frame's ``rho``), candidate
    ``valid and |2 r| > SIG``, none while no ``rho`` is known (``row_ok`` 0).
    ``beta X`` is stepped by ``2 beta`` from the row's ``rot0``.  At each
    row's end, ``rnoise`` gives the row's residual noise sums
    (:func:`residual_noise_layout`), which the row solver turns into the
    measured noise of the rows two below.

    Pipeline: clock enable ``ce = ~o.valid | o.ready``, two register stages
    after the pixel store (``V - off`` beside the rounded rotation, then the
    residual) plus the output register.  Latency: 3 clocks from a pixel leaving
    ``pix`` (which happens once its row's ``results`` are there).
    Throughput: one pixel per clock (the stage waits while ``rnoise`` holds a
    row's sums that are not taken: the pipeline's two-entry FIFO takes them).

    Members
    -------
    pix : In(stream.Signature(stored_pixel_layout(v_bits)))
    results : In(stream.Signature(row_results_layout(w)))
    o : Out(pixel_signature(candidate_layout()))
    rnoise : Out(stream.Signature(residual_noise_layout(w)))
    """

    def __init__(self, widths, sig, v_bits=12, sky_fit=True):
        self.w, self.sig, self.v_bits, self.sky_fit = widths, sig, v_bits, bool(sky_fit)
        super().__init__({
            "pix": In(stream.Signature(stored_pixel_layout(v_bits))),
            "results": In(stream.Signature(row_results_layout(widths))),
            "o": Out(pixel_signature(candidate_layout())),
            "rnoise": Out(stream.Signature(residual_noise_layout(widths))),
        })

    def elaborate(self, platform):
        m = Module()
        w = self.w
        res = self.results.payload
        px = self.pix.payload
        ce = Signal()
        in_row = Signal()
        take = Signal()
        m.d.comb += [
            # a row's noise sums not yet taken hold the whole pipeline (the output
            # register still hands over its pixel, below)
            ce.eq((~self.o.valid | self.o.ready) & (~self.rnoise.valid | self.rnoise.ready)),
            take.eq(ce & self.pix.valid & (in_row | self.results.valid)),
            self.pix.ready.eq(take),
            self.results.ready.eq(take & ~in_row),
        ]
        row = data.Signal(row_results_layout(w))
        cur = Mux(in_row, row.as_value(), res.as_value())
        cur = data.View(row_results_layout(w), cur)
        rot = Signal(signed(w["rot"]))
        cur_rot = Mux(in_row, rot, res.rot0)
        with m.If(take):
            m.d.sync += [rot.eq(cur_rot + cur.step), in_row.eq(~px.eol)]
            with m.If(~in_row):
                m.d.sync += row.eq(res)

        # Stage 1: V - off and the rounded rotation, side by side.
        s0 = Signal(); s0_ok = Signal(); s0_sof = Signal(); s0_eol = Signal()
        s0_a = Signal(signed(max(self.v_bits, w["OFF"]) + 1))
        s0_rot = Signal(signed(w["rot"] - 12))
        s0_d = Signal(signed(w["D"]))
        s0_mode = Signal(2)
        s0_en = Signal()
        with m.If(ce):
            m.d.sync += s0.eq(take)
            with m.If(take):
                m.d.sync += [
                    s0_ok.eq(px.ok), s0_sof.eq(px.sof), s0_eol.eq(px.eol),
                    s0_a.eq(px.v - cur.off), s0_rot.eq(round_shift(cur_rot, 13)),
                    s0_d.eq(cur.d), s0_mode.eq(cur.mode), s0_en.eq(cur.en),
                ]
        # Stage 2: the residual.
        s1 = Signal(); s1_ok = Signal(); s1_sof = Signal(); s1_eol = Signal()
        s1_r = Signal(signed(w["r"]))
        s1_d = Signal(signed(w["D"]))
        s1_mode = Signal(2)
        s1_en = Signal()
        with m.If(ce):
            m.d.sync += [
                s1.eq(s0), s1_ok.eq(s0_ok), s1_sof.eq(s0_sof), s1_eol.eq(s0_eol),
                s1_r.eq(s0_a - s0_rot), s1_d.eq(s0_d), s1_mode.eq(s0_mode), s1_en.eq(s0_en),
            ]
        with m.If(~ce & self.o.ready):
            m.d.sync += self.o.valid.eq(0)
        # Stage 3: the threshold.
        r2 = s1_r << 1
        floor_cand = r2 > s1_d
        if self.sky_fit:
            sky_cand = -r2 > s1_d
        else:
            sky_cand = Mux(r2 < 0, -r2, r2) > self.sig
        cand = s1_ok & s1_en & Mux(s1_mode == MODE_FLOOR, floor_cand,
                                   Mux(s1_mode == MODE_NO_FLOOR, sky_cand, 0))
        with m.If(ce):
            m.d.sync += [
                self.o.valid.eq(s1),
                self.o.payload.data.cand.eq(cand), self.o.payload.data.valid.eq(s1_ok),
                self.o.payload.data.row_ok.eq(s1_mode != MODE_NONE),
                self.o.payload.data.floor.eq(s1_mode == MODE_FLOOR),
                self.o.payload.sof.eq(s1_sof), self.o.payload.eol.eq(s1_eol),
            ]
        # The row's residual noise sums: max(-r', 0) over the valid pixels of fitted
        # rows (r' = r on the floor, -r without), handed over at the row's end.
        if self.sky_fit:
            fitted = (s1_mode == MODE_FLOOR) | (s1_mode == MODE_NO_FLOOR)
        else:
            fitted = s1_mode == MODE_FLOOR
        below = Mux(s1_mode == MODE_FLOOR, -s1_r, s1_r)
        part = Mux(s1_ok & fitted & (below > 0), below, 0)
        count = s1_ok & fitted
        acc_a = Signal(unsigned(w["ra"]))
        acc_n = Signal(unsigned(w["n"]))
        acc_first = Signal()
        with m.If(self.rnoise.ready):
            m.d.sync += self.rnoise.valid.eq(0)
        with m.If(ce & s1):
            with m.If(s1_eol):
                m.d.sync += [
                    self.rnoise.valid.eq(1),
                    self.rnoise.payload.a.eq(acc_a + part), self.rnoise.payload.n.eq(acc_n + count),
                    self.rnoise.payload.first.eq(acc_first | s1_sof),
                    acc_a.eq(0), acc_n.eq(0), acc_first.eq(0),
                ]
            with m.Else():
                m.d.sync += [acc_a.eq(acc_a + part), acc_n.eq(acc_n + count),
                             acc_first.eq(acc_first | s1_sof)]
        return m
