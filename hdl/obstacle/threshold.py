"""Obstacle pipeline, output side: de-rotation, de-translation, normalisation, threshold."""

from amaranth.hdl import Module, Mux, Signal, signed, unsigned
from amaranth.lib import data, stream, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.arith.fixed import round_shift
from ridgeflow.hdl.obstacle.gate import stored_pixel_layout
from ridgeflow.hdl.obstacle.solver import (MODE_FLOOR, MODE_NO_FLOOR, MODE_NONE, residual_noise_layout,
                                          row_results_layout)
from ridgeflow.hdl.stream.pixel import pixel_signature
from ridgeflow.hdl.stream.stage import Pipeline, built_latency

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

    Pipeline (:class:`~ridgeflow.hdl.stream.stage.Pipeline`, one group: one
    clock enable ``ce = ~o.valid | o.ready`` over its registers): two register
    stages after the pixel store (``V - off`` beside the rounded rotation, then
    the residual) plus the output register.  Latency (:attr:`latency`, the
    stages built): 3 clocks from a pixel leaving ``pix`` (which happens once
    its row's ``results`` are there).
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

    @property
    def latency(self):
        """Clocks from a pixel leaving ``pix`` to its candidate on ``o``: the stages built."""
        return built_latency(self._build)

    def elaborate(self, platform):
        m = Module()
        self._build(m)
        return m

    def _build(self, m):
        w = self.w
        res = self.results.payload
        px = self.pix.payload
        in_row = Signal()
        # a row's noise sums not yet taken hold the pipeline (the output register
        # still hands over its pixel)
        p = Pipeline(m, valid=self.pix.valid & (in_row | self.results.valid),
                     sideband={"sof": px.sof, "eol": px.eol}, name="thr")
        m.d.comb += [self.pix.ready.eq(p.take), self.results.ready.eq(p.take & ~in_row)]
        row = data.Signal(row_results_layout(w))
        cur = Mux(in_row, row.as_value(), res.as_value())
        cur = data.View(row_results_layout(w), cur)
        rot = Signal(signed(w["rot"]))
        cur_rot = Mux(in_row, rot, res.rot0)
        with m.If(p.take):
            m.d.sync += [rot.eq(cur_rot + cur.step), in_row.eq(~px.eol)]
            with m.If(~in_row):
                m.d.sync += row.eq(res)

        # Stage 1: V - off and the rounded rotation, side by side.
        s0 = p.stage({"ok": px.ok, "a": px.v - cur.off, "rot": round_shift(cur_rot, 13),
                      "d": cur.d, "mode": cur.mode, "en": cur.en}, "s0",
                     shape={"ok": 1, "a": signed(max(self.v_bits, w["OFF"]) + 1),
                            "rot": signed(w["rot"] - 12), "d": signed(w["D"]), "mode": 2,
                            "en": 1})
        # Stage 2: the residual.
        s1 = p.stage({"ok": s0["ok"], "r": s0["a"] - s0["rot"], "d": s0["d"],
                      "mode": s0["mode"], "en": s0["en"]}, "s1", shape={"r": signed(w["r"])})
        s1_r, s1_d, s1_mode, s1_ok = s1["r"], s1["d"], s1["mode"], s1["ok"]
        p.hold(self.rnoise.valid & ~self.rnoise.ready)
        ce, s1_valid, s1_sof, s1_eol = p.enable, p.valid, p.sideband["sof"], p.sideband["eol"]
        # Stage 3: the threshold.
        r2 = s1_r << 1
        floor_cand = r2 > s1_d
        if self.sky_fit:
            sky_cand = -r2 > s1_d
        else:
            sky_cand = Mux(r2 < 0, -r2, r2) > self.sig
        cand = s1_ok & s1["en"] & Mux(s1_mode == MODE_FLOOR, floor_cand,
                                      Mux(s1_mode == MODE_NO_FLOOR, sky_cand, 0))
        p.output(self.o, {"cand": cand, "valid": s1_ok, "row_ok": s1_mode != MODE_NONE,
                          "floor": s1_mode == MODE_FLOOR})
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
        with m.If(ce & s1_valid):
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
        return p
