"""The obstacle pipeline: the vertical flow in, an obstacle mask and the ego-motion out.

Bit-exact with :class:`ridgeflow.golden.obstacle.model.IntegerObstacleModel` (the contract;
its docstring gives every formula, format and design choice)::

    i (v, valid) -> pre-filter
                     |
    (v', valid) ->  RowGate --pix--> [pixel FIFO, 2 rows] --------> ResidualThreshold
                       |  ^                                          ^   |    |
                     sums params                               results rnoise  v
                       v  |                                          |   |  SpatialMajority
                      RowSolver (one multiplier, one divider) -------'   |    |
                          ^---------------------------------------------'  TemporalVote -> o

* the pre-filter (``prefilter_taps``, the flow core's velocity mask): ``v`` saturated
  to s12, then two :class:`~ridgeflow.hdl.stream.fir.FIR1D` passes (``y`` exact sums,
  its line buffer 6 rows of s12 and the valid flag; ``x`` one rounding and a
  saturation to s12; 3 rows and about 15 clocks of latency), the valid flag with
  the centre tap;
* :class:`~ridgeflow.hdl.obstacle.gate.RowGate` gates each pixel of row ``j`` against
  the prior from row ``j - 2`` and accumulates the row's sums;
* :class:`~ridgeflow.hdl.obstacle.solver.RowSolver` turns each row's sums into its
  slope, offset, measured noise ``N_j`` (from the residual noise sums of the rows
  up to ``j - 2``), normaliser and enable (and the gate of row ``j + 2``, widened
  by ``N_j``) while the next row streams in, and the frame's ``rho`` and ``K`` at
  its end;
* the row waits in a FIFO (``2 * width + 64`` pixels of 15 bits) until its
  results are known, then :class:`~ridgeflow.hdl.obstacle.threshold.ResidualThreshold`
  de-rotates, de-translates, normalises and thresholds it, and hands the row's
  residual noise sums back to the solver (``rnoise``, a two-entry FIFO);
* :class:`~ridgeflow.hdl.obstacle.spatial_majority.SpatialMajority` (17 x 33, >= 340) and
  :class:`~ridgeflow.hdl.obstacle.temporal_vote.TemporalVote` (1 of 3, two bits per pixel on
  chip, or the last two majority frames from an external store) smooth the
  candidates.

The camera and the frame size are elaboration parameters (the constants
``S_j``, ``Q_j``, ``X_0``, the seed and the thresholds are computed from them
by the integer model); every frame must be ``width x height`` (the sensor's
input guard makes sure of it).

Throughput: one pixel per clock when a row lasts at least the row solver's
step (about 170 clocks for a floor row with a trusted fit, see
:class:`~ridgeflow.hdl.obstacle.solver.RowSolver`); narrower frames are slowed down at
each row start, never wrong.  A new frame's first row also waits for the last
frame's end step (about 65 clocks): a few lines of vertical blanking hide it.
Latency: a row leaves the threshold when its results are known (about its
solver step after its last pixel), then the majority's 2 rows and the vote.
Output: one mask pixel per input pixel, ``obstacle`` already ANDed with
``valid``.
"""

from amaranth.hdl import Module, signed
from amaranth.lib import data, wiring
from amaranth.lib.fifo import SyncFIFO, SyncFIFOBuffered
from amaranth.lib.wiring import In, Out

from ridgeflow.golden.fixedpoint import round_shift as int_round_shift
from ridgeflow.golden.fixedpoint import signed_bits_for
from ridgeflow.golden.obstacle.model import Camera, IntegerObstacleModel, ObstacleParams

from ridgeflow.golden.obstacle.prefilter import prefilter_shift
from ridgeflow.hdl.arith.fixed import saturate as hw_saturate
from ridgeflow.hdl.stream.fir import FIR1D
from ridgeflow.hdl.stream.line_buffer import check_dimension
from ridgeflow.hdl.stream.pixel_map import PixelMap
from ridgeflow.hdl.obstacle.gate import RowGate, obstacle_input_layout, stored_pixel_layout
from ridgeflow.hdl.obstacle.solver import RowSolver
from ridgeflow.hdl.obstacle.threshold import ResidualThreshold, candidate_layout
from ridgeflow.hdl.stream.pixel import pixel_signature
from ridgeflow.hdl.memory.frame_store import stored_layout
from ridgeflow.hdl.obstacle.spatial_majority import SpatialMajority, majority_layout
from ridgeflow.hdl.obstacle.temporal_vote import TemporalVote, mask_layout

#: Entries of each FIFO between the gate, the solver and the threshold (sums, 164 bits;
#: params, 105; results, 84 at 320x240).  They carry one item per row, and the producer
#: of the next item is at least a row time behind, so one register each is enough:
#: Verilator throughput on near_obstacle is the same with 1 and 4 entries (64x48: 0.448
#: pixels/clock, rows shorter than the solver's step; 208x156: 1.0; 208x156 with 30 %
#: input stalls: 0.699), and 4 entries cost the FX60 sensor 1,203 flip-flops (25,196
#: with 4, 23,993 with 1; ridgeflow synth --family xc4v --device xc4vfx60).
ROW_FIFO_DEPTH = 1
#: Entries between the threshold's residual noise sums and the row solver, which takes
#: row ``j - 2``'s when it starts row ``j``: rows ``j - 2`` and ``j - 1`` may both have
#: left the threshold by then (and at a frame's start the last frame's two last rows,
#: which the solver drops, come before them); 35 bits each at 320x240.
RNOISE_FIFO_DEPTH = 2

__all__ = ["ObstaclePipeline", "obstacle_widths", "obstacle_constants"]


def _ubits(v):
    return max(int(v), 1).bit_length()


def _sbits(maxabs):
    return signed_bits_for(-int(maxabs), int(maxabs))


def obstacle_constants(model: IntegerObstacleModel) -> dict:
    """The elaboration constants of the pipeline, from the integer model."""
    return {
        "W": model.W, "H": model.H, "S": [int(s) for s in model.S],
        "Q": [int(q) for q in model.Q], "S_MIN": model.S_MIN, "X0": -model.C2,
        "SEED_DEN": model.SEED_DEN, "SIG": model.SIG, "N_MIN": model.N_MIN,
        "DECAY_SHIFT": model.DECAY_SHIFT, "OFF_MAX": model.OFF_MAX,
        "GATE_LO": model.GATE_LO, "GATE_HI": model.GATE_HI, "Q_F": model.Q_F,
        "GATE_N": model.GATE_N, "NOISE_K": model.NOISE_K, "SKY_K": model.SKY_K,
        "PARALLAX_K": model.PARALLAX_K, "PAR_SHIFT": model.PAR_SHIFT, "CONS": model.CONS,
        "CAP": model.CAP,
        "NOISE_SEED": model.NOISE_SEED,
        "NOISE_SHIFT": model.NOISE_SHIFT, "N_F": model.N_F, "SKY_FIT": int(model.p.sky_fit),
        "MOTION": int(model.p.no_floor_rows == "motion"),
    }


def obstacle_widths(model: IntegerObstacleModel) -> dict:
    """Register widths of the pipeline, from the extreme values the integer
    model's formats allow for this camera and frame size (with a bit of
    margin on the accumulated sums)."""
    W = model.W
    mw = model.widths()
    xmax = int(abs(model.X).max())
    smax = int(abs(model.S).max())
    qmax = int(model.Q.max())
    bmax = 1 << 19
    vmax = 1 << 11
    pmax = int_round_shift(4096 * qmax, 16) + 1
    nmax = model.NOISE_MAX
    w = {
        "X": _sbits(xmax + 2), "XX": _ubits((xmax + 2) ** 2), "n": _ubits(W),
        "SX": mw["SX"], "SXX": _ubits(W * xmax * xmax), "SV": mw["SV"], "SXV": mw["SXV"],
        "P": _sbits(pmax), "B": 20, "OFF": 13, "N": model.N_BITS,
        "S": _sbits(smax), "Q": _ubits(qmax),
    }
    w["D"] = _sbits(4096 + model.SIG + ((max(model.NOISE_K, model.SKY_K) * nmax + 8) >> 4))
    w["gate"] = _sbits(max(max(model.GATE_LO, model.GATE_HI) * (pmax + model.SIG),
                           model.GATE_N * nmax)) + 1
    w["rot"] = _sbits(bmax * (xmax + 2) + 2 * bmax * W) + 1
    rot13 = (bmax * xmax >> 13) + 1
    w["e"] = _sbits(vmax + pmax + rot13) + 1
    w["r"] = _sbits(vmax + 4096 + rot13) + 1
    # the residual noise sums: max(-r', 0) <= 2^(r-1) per pixel; the running sums reach
    # 1 / (1 - decay) rows
    w["ra"] = _ubits(W << (w["r"] - 1))
    runs = 1 << model.NOISE_SHIFT
    w["noise_a"] = _ubits(runs * (W << (w["r"] - 1)))
    w["noise_b"] = _ubits(runs * W)
    # The speed estimate's quotient: |K| <= max |off| / min Sq^2 * 2^20.
    floor_sq = [int(q) for q, f in zip(model.Sq, model.floor) if f]
    sq_min = min(floor_sq) if floor_sq else 1
    w["K"] = _sbits(((4096 << 20) // max(sq_min * sq_min, 1)) + 1) + 1
    sbits, nb = w["S"], w["n"] + 1
    w["mul_a"] = max(nb, w["SX"], sbits, w["Q"] + 1, _sbits(model.C2), 24, 20, 2 * sbits)
    w["mul_b"] = max(w["SXV"], w["SV"], w["SXX"] + 1, w["SX"], sbits, 20, nb + 20,
                     2 * sbits, 24, 13, nb + 13, 4 * sbits, _ubits(model.SEED_DEN) + 1, w["K"])
    # The row fit's products and differences: |n SXV|, |SX SV| <= W^2 xmax vmax,
    # n SXX, SX^2 <= W^2 xmax^2.
    w["t"] = _sbits(2 * W * W * xmax * max(vmax, xmax)) + 1
    w["yaw_row"] = _sbits(max(W * bmax * smax, W * smax * smax)) + 1
    for key in ("num", "den", "yaw_num", "yaw_den", "speed_num", "speed_den"):
        w[key] = mw[key] + 2
    w["model"] = w["K"] + 2 * w["S"] - 20 + 1
    w["div_n"] = max(w["t"] + 13, w["num"] + 12, w["yaw_num"] + 12, w["speed_num"] + 20,
                     max(w["SV"] + 13, 20 + w["SX"]) + 1, w["noise_a"] + model.N_F + 2) + 1
    w["div_d"] = max(w["t"], w["den"], w["n"] + 13, w["yaw_den"], w["speed_den"],
                     w["noise_b"])
    w["div_q"] = max(24, w["K"] - 1)
    return w


class ObstaclePipeline(wiring.Component):
    """Obstacle detection on the flow core's output stream (see the module docstring).

    Parameters
    ----------
    camera : ridgeflow.golden.obstacle.model.Camera
    width, height : int
        The frame size (elaboration constants).
    params : ridgeflow.golden.obstacle.model.ObstacleParams, optional
    history : "onchip" or "external"
        Where the temporal vote keeps its history (:class:`~ridgeflow.hdl.obstacle.temporal_vote.TemporalVote`):
        on chip (38 RAMB16 at 640x480), or in an external frame store between
        ``hist_o`` and ``hist_i`` (the sensor's
        :class:`~ridgeflow.hdl.memory.axi_frame_store.ExternalFrameStores`, ``hist_depth =
        temporal_frames - 1``).

    Members
    -------
    i : In(pixel_signature(obstacle_input_layout()))
        ``v`` (s4.8 in 16 bits, saturated to s12 inside) and ``valid``.
    o : Out(pixel_signature(mask_layout()))
        ``obstacle``, ``valid``.
    rho : Out(signed(24))
        The last frame's slope estimate (2^-28 / px; yaw = -rho f / 2^28 rad/frame).
    speed_k : Out(signed(...))
        The last frame's translation estimate K (2^-24 / px / frame; speed =
        K f h / 2^24 m/frame).
    rho_known, speed_known : Out(1)
    estimate : Out(1)
        One-clock pulse when a frame's estimates are updated.
    error : Out(1)
        Sticky: an internal hand-over overflowed (cannot happen with frames of
        the elaboration size).
    hist_o : Out(pixel_signature(majority_layout())), with ``history="external"``
        The spatial majority stream, to the history store.
    hist_i : In(pixel_signature(stored_layout(majority_layout(), temporal_frames - 1)))
        The same from the history store, with the previous frames' pixels.
    """

    def __init__(self, camera, width, height, params=None, history="onchip"):
        if not isinstance(camera, Camera):
            raise TypeError(f"camera must be a ridgeflow.golden.obstacle.model.Camera, not {camera!r}")
        check_dimension("width", width, minimum=8)
        check_dimension("height", height, minimum=3)
        self.camera, self.width, self.height = camera, width, height
        self.params = params or ObstacleParams()
        self.model = IntegerObstacleModel(camera, width, height, self.params)
        if self.model.SEED_DEN <= 1 << 12:
            raise ValueError(f"the slope seed weight {self.model.SEED_DEN} must exceed 4096 "
                             "(focal length too short for the frame width)")
        self.widths = obstacle_widths(self.model)
        self.consts = obstacle_constants(self.model)
        if history not in ("onchip", "external"):
            raise ValueError(f"history must be 'onchip' or 'external', not {history!r}")
        if history == "external" and self.params.temporal_frames < 2:
            raise ValueError("an external history needs at least 2 temporal frames")
        self.history = history
        members = {
            "i": In(pixel_signature(obstacle_input_layout())),
            "o": Out(pixel_signature(mask_layout())),
            "rho": Out(signed(24)), "speed_k": Out(signed(self.widths["K"])),
            "rho_known": Out(1), "speed_known": Out(1), "estimate": Out(1),
            "error": Out(1),
        }
        if history == "external":
            members["hist_o"] = Out(pixel_signature(majority_layout()))
            members["hist_i"] = In(pixel_signature(
                stored_layout(majority_layout(), self.params.temporal_frames - 1)))
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        w, c, p = self.widths, self.consts, self.params
        W, H = self.width, self.height
        m.submodules.gate = gate = RowGate(w, c["X0"])
        m.submodules.solver = solver = RowSolver(w, c)
        m.submodules.threshold = thr = ResidualThreshold(w, c["SIG"], sky_fit=c["SKY_FIT"])
        if p.prefilter_taps == (1,):
            wiring.connect(m, wiring.flipped(self.i), gate.i)
        else:
            self._prefilter(m, gate.i)

        pix_layout = stored_pixel_layout(12)
        m.submodules.pix_fifo = pix_fifo = SyncFIFOBuffered(
            width=pix_layout.size, depth=2 * W + 64)
        m.d.comb += [
            pix_fifo.w_data.eq(gate.pix.payload.as_value()),
            pix_fifo.w_en.eq(gate.pix.valid), gate.pix.ready.eq(pix_fifo.w_rdy),
            thr.pix.payload.eq(pix_fifo.r_data), thr.pix.valid.eq(pix_fifo.r_rdy),
            pix_fifo.r_en.eq(thr.pix.ready),
        ]
        fifos = {}
        for name, src, dst, depth in (("sums", gate.sums, solver.sums, ROW_FIFO_DEPTH),
                                      ("params", solver.params, gate.params, ROW_FIFO_DEPTH),
                                      ("results", solver.results, thr.results, ROW_FIFO_DEPTH),
                                      ("rnoise", thr.rnoise, solver.rnoise, RNOISE_FIFO_DEPTH)):
            layout = src.payload.shape()
            # SyncFIFOBuffered of depth 2 would hold a one-entry memory with a 0-bit
            # address (Verilog [-1:0], which Verilator's lint rejects): a plain SyncFIFO
            fifo = SyncFIFOBuffered if depth == 1 else SyncFIFO
            fifos[name] = f = fifo(width=layout.size, depth=depth)
            m.submodules[f"{name}_fifo"] = f
            m.d.comb += [
                f.w_data.eq(src.payload.as_value()), f.w_en.eq(src.valid),
                src.ready.eq(f.w_rdy),
                dst.payload.eq(f.r_data), dst.valid.eq(f.r_rdy), f.r_en.eq(dst.ready),
            ]

        m.submodules.majority = maj = SpatialMajority(
            candidate_layout(), p.spatial_size, p.spatial_min, W, H, cols=p.spatial_width)
        m.submodules.vote = vote = TemporalVote(p.temporal_frames, p.temporal_min, W, H,
                                                history=self.history)
        wiring.connect(m, thr.o, maj.i)
        m.d.comb += [maj.width.eq(W), maj.height.eq(H)]
        if self.history == "external":
            wiring.connect(m, maj.o, wiring.flipped(self.hist_o))
            wiring.connect(m, wiring.flipped(self.hist_i), vote.i)
        else:
            wiring.connect(m, maj.o, vote.i)
        wiring.connect(m, vote.o, wiring.flipped(self.o))
        m.d.comb += [
            self.rho.eq(solver.rho), self.speed_k.eq(solver.speed_k),
            self.rho_known.eq(solver.rho_known), self.speed_known.eq(solver.speed_known),
            self.estimate.eq(solver.estimate), self.error.eq(gate.overflow),
        ]
        return m

    def _prefilter(self, m, dst):
        """``v`` saturated to s12, then the separable pre-filter (``y`` exact sums, ``x`` one
        rounding and a saturation to s12, the valid flag with the centre tap), into ``dst``
        (the gate's input).

        The ``y`` pass comes first, so that its line buffer holds the 12-bit input (6 rows
        of s12 and the valid flag: 78 bits a column) rather than the ``x`` pass's s15 sums
        (96 bits a column).  With exact sums, edges replicated along each axis and one
        rounding at the end, the order of the passes does not change a bit of the result
        (:func:`~ridgeflow.golden.obstacle.prefilter.prefilter_v`).
        """
        taps, W, H = self.params.prefilter_taps, self.width, self.height
        shift = prefilter_shift(taps)
        vb = IntegerObstacleModel.V_BITS
        v12 = data.StructLayout({"v": signed(vb), "valid": 1})
        sat = PixelMap(obstacle_input_layout(), v12,
                       lambda d: {"v": hw_saturate(d.v, vb), "valid": d.valid})
        fy = FIR1D(taps, v12, 0, vb + shift // 2, "y", W, H, saturate=False,
                   centre=("valid",))
        fx = FIR1D(taps, fy.out_shape, shift, vb, "x", W, H, saturate=True,
                   centre=("valid",))
        m.submodules.prefilter_sat = sat
        m.submodules.prefilter_y = fy
        m.submodules.prefilter_x = fx
        wiring.connect(m, wiring.flipped(self.i), sat.i)
        wiring.connect(m, sat.o, fy.i)
        wiring.connect(m, fy.o, fx.i)
        out = fx.o.payload
        m.d.comb += [
            fx.width.eq(W), fx.height.eq(H), fy.width.eq(W), fy.height.eq(H),
            dst.valid.eq(fx.o.valid), fx.o.ready.eq(dst.ready),
            dst.payload.data.v.eq(out.data.v), dst.payload.data.valid.eq(out.data.valid),
            dst.payload.sof.eq(out.sof), dst.payload.eol.eq(out.eol),
        ]
