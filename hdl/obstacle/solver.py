"""Obstacle pipeline, row solver: slopes, rho, offsets, the next gates and the frame estimates.

A small sequencer with one shared multiplier and one
:class:`~ridgeflow.hdl.arith.round_divider.RoundDivider`; it processes the rows of a frame in
order, one at a time, exactly as :class:`ridgeflow.golden.obstacle.model.IntegerObstacleModel`
does (see that class for the formulas and formats).

The multiplier is a three-stage pipeline (:data:`MUL_LATENCY` clocks from the state that
gives its operands to the state that reads ``prod``): the operands, which the sequencer's
state selects, are registered; then the partial products of ``a`` with 17-bit slices of
``b`` (a few MULT18X18D / DSP blocks each, and their adders); then their sum.  The
operand multiplexer, the wide product and the final sum were one clock before
(``fsm_state -> prod`` limited the whole sensor to 35 MHz on the ECP5).  A state that
gives operands goes to the state that reads the product through
``MUL_LATENCY - 1`` wait states (:func:`RowSolver.elaborate`'s ``after_mul``).
"""

from amaranth.hdl import Cat, Const, Module, Mux, Signal, signed, unsigned
from amaranth.lib import data, stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.arith.fixed import round_shift, saturate
from ridgeflow.hdl.obstacle.gate import gate_params_layout, row_sums_layout
from ridgeflow.hdl.arith.round_divider import RoundDivider

__all__ = ["RowSolver", "row_results_layout", "MODE_FLOOR", "MODE_NO_FLOOR", "MODE_NONE",
           "MUL_LATENCY"]

#: Clocks from a state that gives the multiplier its operands to ``prod``.
MUL_LATENCY = 3
#: The slice of ``b`` each partial product takes (unsigned low slices, a signed top one).
MUL_SLICE = 17

#: Row modes of :func:`row_results_layout`.
MODE_FLOOR, MODE_NO_FLOOR, MODE_NONE = 0, 1, 2


def _times(x, c):
    """``x * c`` for a small constant ``c >= 0`` as shifts and adds (no multiplier)."""
    terms = [x << k for k in range(c.bit_length()) if c >> k & 1]
    return sum(terms[1:], terms[0]) if terms else 0


def row_results_layout(w):
    """The results of one row (to the threshold stage): ``mode``, ``en`` (the row may
    have candidates), offset ``off``, normaliser ``d``, ``rot0 = beta * X_0`` and
    ``step = 2 beta``."""
    return data.StructLayout({
        "mode": unsigned(2), "en": 1, "off": signed(w["OFF"]), "d": signed(w["D"]),
        "rot0": signed(w["rot"]), "step": signed(w["B"] + 1),
    })


class RowSolver(wiring.Component):
    """Process each row's sums into its results and the gate of the row two below.

    Per frame: a start step (the slope seed from the previous frame's ``rho``
    and the gates of rows 0 and 1), one step per row in order (floor rows:
    slope ``B``, running ``num``/``den``, ``rho``, ``beta``, offset, the yaw
    and speed sums; rows without floor, with ``sky_fit``: the same slope fit
    and no offset, else ``beta`` from the previous frame's ``rho``; every
    fitted row: the running noise sums and ``N_j``, the normaliser ``d`` and
    the enable ``en`` from the noise and the last frame's ground model
    ``round_shift(K Sq_j^2, 20)``), and an end step (``rho`` and ``K`` of the
    frame).

    Latency: a floor row's results and next gate are ready about 175 clocks
    after its sums (four divisions of 20, 24, 13 and 15 quotient bits, about
    20 products of three clocks each and the hand-overs); a frame's estimates about 60 clocks
    after its last row.  Throughput: one row at a time; the input side waits for the
    gates, so rows narrower than the solver's step time run below one pixel per
    clock (the output stays exact).

    Members
    -------
    sums : In(stream.Signature(row_sums_layout(w)))
    params : Out(stream.Signature(gate_params_layout(w)))
    results : Out(stream.Signature(row_results_layout(w)))
    rho : Out(signed(24))
        The last frame's ``R_prev`` (2^-28 / px), valid when ``rho_known``.
    speed_k : Out(signed(w["K"]))
        The last frame's ``K`` (2^-24 / px / frame), valid when ``speed_known``.
    rho_known, speed_known : Out(1)
    estimate : Out(1)
        One-clock pulse when a frame's estimates are updated.
    """

    def __init__(self, widths, consts):
        self.w, self.c = widths, consts
        super().__init__({
            "sums": In(stream.Signature(row_sums_layout(widths))),
            "params": Out(stream.Signature(gate_params_layout(widths))),
            "results": Out(stream.Signature(row_results_layout(widths))),
            "rho": Out(signed(24)), "speed_k": Out(signed(widths["K"])),
            "rho_known": Out(1), "speed_known": Out(1), "estimate": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        w, c = self.w, self.c
        H = c["H"]
        B_BITS, RHO_BITS, OFF_BITS = 20, 24, 13

        # ---- row constants: S_j at row j, (S, Q) at row j + 2 --------------
        rom_w = w["S"] + w["Q"]
        init = [(int(s) & ((1 << w["S"]) - 1)) | (int(q) << w["S"])
                for s, q in zip(c["S"], c["Q"])]
        m.submodules.rom = rom = Memory(shape=unsigned(rom_w), depth=H, init=init)
        port_j = rom.read_port()
        port_j2 = rom.read_port()
        jj = Signal(range(-2, H + 3))            # row being processed (-2, -1: frame start)
        m.d.comb += [port_j.addr.eq(jj), port_j2.addr.eq(jj + 2)]
        S = Signal(signed(w["S"]))
        S2 = Signal(signed(w["S"]))
        Q2 = Signal(unsigned(w["Q"]))
        m.d.comb += [S.eq(port_j.data[:w["S"]]), S2.eq(port_j2.data[:w["S"]]),
                     Q2.eq(port_j2.data[w["S"]:])]
        Sq = Signal(signed(w["S"]))
        m.d.comb += Sq.eq(round_shift(S, 2))
        floor_j = S > c["S_MIN"]

        # ---- shared multiplier and divider ---------------------------------
        mul_a = Signal(signed(w["mul_a"]))
        mul_b = Signal(signed(w["mul_b"]))
        prod = Signal(signed(w["mul_a"] + w["mul_b"]))
        # stage 1: the operands the state selected; stage 2: a x (17-bit slices of b);
        # stage 3: their sum.  a * b = sum_k a * b_k 2^(17 k), b_k unsigned but the top
        # slice, which carries b's sign.
        a_r = Signal.like(mul_a)
        b_r = Signal.like(mul_b)
        m.d.sync += [a_r.eq(mul_a), b_r.eq(mul_b)]
        nb = w["mul_b"]
        bounds = list(range(0, nb, MUL_SLICE))
        partials = []
        for k, lo in enumerate(bounds):
            hi = min(lo + MUL_SLICE, nb)
            top = k == len(bounds) - 1
            piece = b_r[lo:hi].as_signed() if top else Cat(b_r[lo:hi], Const(0, 1)).as_signed()
            pp = Signal(signed(w["mul_a"] + (hi - lo) + (0 if top else 1)), name=f"pp{k}")
            m.d.sync += pp.eq(a_r * piece)
            partials.append((pp, lo))
        total = partials[0][0] << partials[0][1]
        for pp, lo in partials[1:]:
            total = total + (pp << lo)
        m.d.sync += prod.eq(total)
        N_DIV = w["N"] + 1                         # the noise's quotient (saturated to u14)
        m.submodules.div = div = RoundDivider(w["div_n"], w["div_d"], w["div_q"],
                                               (B_BITS, RHO_BITS, OFF_BITS, w["K"] - 1, N_DIV))

        def mul(a, b):
            return [mul_a.eq(a), mul_b.eq(b)]

        def divide(n, d, qbits):
            return [div.start.eq(1), div.n.eq(n), div.d.eq(d), div.qbits.eq(qbits)]

        mul_targets = []

        def after_mul(target):
            """The next state of one that gives the multiplier operands: ``target``
            after ``MUL_LATENCY - 1`` wait states, when ``prod`` holds the product."""
            if target not in mul_targets:
                mul_targets.append(target)
            return f"{target}_MUL_WAIT_1"

        # ---- state ----------------------------------------------------------
        sums = data.Signal(row_sums_layout(w))
        num = Signal(signed(w["num"]))
        den = Signal(signed(w["den"]))
        R_cur = Signal(signed(RHO_BITS))
        R_prev = self.rho
        K = self.speed_k
        yn = Signal(signed(w["yaw_num"])); yd = Signal(signed(w["yaw_den"]))
        kn = Signal(signed(w["speed_num"])); kd = Signal(signed(w["speed_den"]))
        t = Signal(signed(w["t"]))
        sn = Signal(signed(w["t"]))
        sd = Signal(signed(w["t"]))
        SS = Signal(signed(2 * w["S"]))
        trusted = Signal()
        B = Signal(signed(B_BITS))
        nBS = Signal(signed(w["yaw_row"]))
        nSS = Signal(signed(w["yaw_row"]))
        beta = Signal(signed(B_BITS))
        off = Signal(signed(OFF_BITS))
        off_p = Signal(signed(OFF_BITS))          # offset used for the gate of row j + 2
        Sq2 = Signal(signed(2 * w["S"]))
        gp = data.Signal(gate_params_layout(w))
        rs = data.Signal(row_results_layout(w))
        m.d.comb += [self.params.payload.eq(gp), self.results.payload.eq(rs)]
        m.d.sync += self.estimate.eq(0)
        # the noise: running sums, this row's N, the last row's, the row class
        nsa = Signal(unsigned(w["noise_a"]))
        nsb = Signal(unsigned(w["noise_b"]))
        N_cur = Signal(unsigned(w["N"]), init=c["NOISE_SEED"])   # N_j (N_{j-1} before row j)
        last_floor = Signal()
        started = Signal()                         # a row of this frame was processed
        k_known = Signal()                         # the last frame's K, for the consistency
        model = Signal(signed(w["model"]))

        n_s = Cat(sums.n, Const(0, 1)).as_signed()    # n as a signed operand
        use_all = ~trusted & (sums.na >= c["N_MIN"])
        cn = Mux(trusted, sums.n, sums.na)
        csx = Mux(trusted, sums.sx, sums.sxa)
        csv = Mux(trusted, sums.sv, sums.sva)
        ds, ns = c["DECAY_SHIFT"], c["NOISE_SHIFT"]
        sig = c["SIG"]
        sky_fit = c["SKY_FIT"]
        crossed = started & (floor_j != last_floor)   # the horizon lies between j-1 and j
        floor_j2 = S2 > c["S_MIN"]

        with m.FSM(init="FRAME_START"):
            # -- frame start: the slope seed, then the gates of rows 0 and 1
            with m.State("FRAME_START"):
                m.d.sync += [jj.eq(-2), off_p.eq(0), started.eq(0), N_cur.eq(c["NOISE_SEED"]),
                             nsa.eq(0), nsb.eq(0), k_known.eq(self.speed_known)]
                m.d.comb += mul(R_prev, c["SEED_DEN"])
                with m.If(self.rho_known):
                    m.next = after_mul("SEED")
                with m.Else():
                    m.d.sync += [num.eq(0), den.eq(0), R_cur.eq(0)]
                    m.next = "WAIT"
            with m.State("SEED"):
                # round_div(round_shift(R SD, 12) << 12, SD) == R when SD > 2^12 (checked).
                m.d.sync += [num.eq(round_shift(prod, 12)), den.eq(c["SEED_DEN"]),
                             R_cur.eq(R_prev)]
                m.next = "WAIT"
            with m.State("WAIT"):                      # the ROM reads the new row
                with m.If(jj < 0):
                    m.next = "GATE"
                with m.Elif(jj == H):
                    m.next = "FRAME_END"
                with m.Else():
                    m.next = "IDLE"

            # -- the gate of row j + 2 from off_p, R_cur and the noise N_j
            with m.State("GATE"):
                m.d.comb += mul(Q2, off_p)
                m.next = after_mul("GATE_P")
            with m.State("GATE_P"):
                m.d.sync += gp.p.eq(round_shift(prod, c["Q_F"]))
                m.d.comb += mul(S2, R_cur)
                m.next = after_mul("GATE_B")
            with m.State("GATE_B"):
                m.d.sync += gp.bp.eq(saturate(round_shift(prod, 12), B_BITS))
                m.next = "GATE_ROT"
            with m.State("GATE_ROT"):
                m.d.comb += mul(c["X0"], gp.bp)
                dp = Mux(gp.p > 0, gp.p, 0) + sig
                # N_{j-2} for the gate of row j+2 only on the same side of the horizon
                ng = Mux((jj >= 0) & (floor_j == floor_j2), N_cur, c["NOISE_SEED"])
                below = _times(dp, c["GATE_LO"])
                wide = _times(ng, c["GATE_N"])
                lo_abs = Mux(wide > below, wide, below)
                hi_abs = _times(dp, c["GATE_HI"])
                with m.If(floor_j2):
                    m.d.sync += [gp.lo.eq(-lo_abs), gp.hi.eq(hi_abs), gp.sky.eq(0)]
                with m.Else():
                    m.d.sync += [gp.lo.eq(-hi_abs), gp.hi.eq(lo_abs), gp.sky.eq(1)]
                m.next = after_mul("GATE_ROT2")
            with m.State("GATE_ROT2"):
                m.d.sync += gp.rot0.eq(prod)
                m.next = "GATE_PUSH"
            with m.State("GATE_PUSH"):
                m.d.comb += self.params.valid.eq(1)
                with m.If(self.params.ready):
                    m.next = "NEXT"

            with m.State("NEXT"):
                m.d.sync += jj.eq(jj + 1)
                m.next = "WAIT"

            # -- a row's sums
            with m.State("IDLE"):
                m.d.comb += self.sums.ready.eq(1)
                with m.If(self.sums.valid):
                    m.d.sync += sums.eq(self.sums.payload)
                    with m.If(floor_j | sky_fit):
                        m.next = "F0"
                    with m.Else():
                        m.d.sync += off_p.eq(0)
                        m.next = "NF0"

            # rows without floor, not fitted: beta from the previous frame's rho
            with m.State("NF0"):
                m.d.comb += mul(S, R_prev)
                m.d.sync += [rs.mode.eq(Mux(self.rho_known, MODE_NO_FLOOR, MODE_NONE)),
                             rs.en.eq(1), rs.off.eq(0), rs.d.eq(sig),
                             last_floor.eq(0), started.eq(1)]
                m.next = after_mul("NF1")
            with m.State("NF1"):
                m.d.sync += beta.eq(saturate(round_shift(prod, 12), B_BITS))
                m.next = "ROT"

            # fitted rows (every floor row; rows without floor too with sky_fit)
            with m.State("F0"):
                m.d.sync += [num.eq(num - (num >> ds)), den.eq(den - (den >> ds)),
                             trusted.eq(sums.n >= c["N_MIN"])]
                m.d.comb += mul(n_s, sums.sxv)
                m.next = after_mul("F1")
            with m.State("F1"):
                m.d.sync += t.eq(prod)
                m.d.comb += mul(sums.sx, sums.sv)
                m.next = after_mul("F2")
            with m.State("F2"):
                m.d.sync += sn.eq(t - prod)
                m.d.comb += mul(n_s, sums.sxx)
                m.next = after_mul("F3")
            with m.State("F3"):
                m.d.sync += t.eq(prod)
                m.d.comb += mul(sums.sx, sums.sx)
                m.next = after_mul("F4")
            with m.State("F4"):
                m.d.sync += sd.eq(t - prod)
                m.d.comb += mul(S, S)
                m.next = after_mul("F5")
            with m.State("F5"):
                m.d.sync += SS.eq(prod)
                with m.If(trusted):
                    m.next = "DIV_B"
                with m.Else():
                    m.next = "DIV_R"
            with m.State("DIV_B"):
                m.d.comb += divide(sn << 13, sd, B_BITS)
                m.next = "WAIT_B"
            with m.State("WAIT_B"):
                with m.If(div.done):
                    m.d.sync += B.eq(saturate(div.q, B_BITS))
                    m.next = "NB"
            with m.State("NB"):
                m.d.comb += mul(n_s, B)
                m.next = after_mul("NBS")
            with m.State("NBS"):
                m.d.comb += mul(S, prod)
                m.next = after_mul("NSS")
            with m.State("NSS"):
                m.d.sync += [nBS.eq(prod), num.eq(num + prod)]
                m.d.comb += mul(n_s, SS)
                m.next = after_mul("DEN")
            with m.State("DEN"):
                m.d.sync += [nSS.eq(prod), den.eq(den + prod)]
                m.next = "DIV_R"
            with m.State("DIV_R"):
                with m.If(den > 0):
                    m.d.comb += divide(num << 12, den, RHO_BITS)
                    m.next = "WAIT_R"
                with m.Else():
                    m.d.sync += R_cur.eq(0)
                    m.next = "BETA"
            with m.State("WAIT_R"):
                with m.If(div.done):
                    m.d.sync += R_cur.eq(saturate(div.q, RHO_BITS))
                    m.next = "BETA"
            with m.State("BETA"):
                m.d.comb += mul(S, R_cur)
                m.next = after_mul("BETA2")
            with m.State("BETA2"):
                m.d.sync += beta.eq(saturate(round_shift(prod, 12), B_BITS))
                with m.If(floor_j):
                    m.next = "OFF"
                with m.Else():
                    m.d.sync += [off.eq(0), off_p.eq(0), rs.mode.eq(MODE_NO_FLOOR),
                                 rs.off.eq(0)]
                    m.next = "NOISE"
            with m.State("OFF"):
                m.d.comb += mul(beta, csx)
                m.next = after_mul("OFF2")
            with m.State("OFF2"):
                with m.If(trusted | use_all):
                    m.d.comb += divide((csv << 13) - prod, cn << 13, OFF_BITS)
                    m.next = "WAIT_OFF"
                with m.Else():
                    m.d.sync += off.eq(saturate(sums.p, OFF_BITS))
                    m.next = "YAW"
            with m.State("WAIT_OFF"):
                with m.If(div.done):
                    m.d.sync += off.eq(saturate(div.q, OFF_BITS))
                    m.next = "YAW"
            with m.State("YAW"):
                m.d.sync += [rs.mode.eq(MODE_FLOOR), rs.off.eq(off), off_p.eq(off)]
                m.d.comb += mul(Sq, Sq)
                with m.If(trusted & (off <= c["OFF_MAX"])):
                    m.d.sync += [yn.eq(yn + nBS), yd.eq(yd + nSS)]
                    m.next = after_mul("K1")
                with m.Else():
                    m.next = "NOISE"
            with m.State("K1"):
                m.d.sync += Sq2.eq(prod)
                m.d.comb += mul(n_s, off)
                m.next = after_mul("K2")
            with m.State("K2"):
                m.d.comb += mul(Sq2, prod)
                m.next = after_mul("K3")
            with m.State("K3"):
                m.d.sync += kn.eq(kn + prod)
                m.d.comb += mul(Sq2, Sq2)
                m.next = after_mul("K4")
            with m.State("K4"):
                m.d.comb += mul(n_s, prod)
                m.next = after_mul("K5")
            with m.State("K5"):
                m.d.sync += kd.eq(kd + prod)
                m.next = "NOISE"

            # the noise of the row: running sums (restarted at the horizon), N_j
            with m.State("NOISE"):
                base_a = Const(0) if ns == 0 else nsa - (nsa >> ns)
                base_b = Const(0) if ns == 0 else nsb - (nsb >> ns)
                new_a = Mux(crossed, 0, base_a) + Mux(trusted, sums.ne, 0)
                new_b = Mux(crossed, 0, base_b) + Mux(trusted, sums.n, 0)
                carry = Mux(crossed, c["NOISE_SEED"], N_cur)
                m.d.sync += [nsa.eq(new_a), nsb.eq(new_b), last_floor.eq(floor_j),
                             started.eq(1)]
                with m.If(trusted):                  # new_b >= N_MIN > 0
                    m.d.comb += divide(new_a << (c["N_F"] + 1), new_b, N_DIV)
                    m.next = "WAIT_N"
                with m.Else():
                    m.d.sync += N_cur.eq(carry)
                    m.next = "CONS1"
            with m.State("WAIT_N"):
                with m.If(div.done):
                    m.d.sync += N_cur.eq(saturate(div.q, N_DIV))
                    m.next = "CONS1"
            # the row's normaliser and whether it may have candidates
            with m.State("CONS1"):
                m.d.comb += mul(Sq, Sq)
                m.next = after_mul("CONS2")
            with m.State("CONS2"):
                m.d.comb += mul(prod, K)
                m.next = after_mul("CONS3")
            with m.State("CONS3"):
                m.d.sync += model.eq(round_shift(prod, 20))
                m.next = "ENABLE"
            with m.State("ENABLE"):
                off16 = off << 4
                noise_part = round_shift(_times(N_cur, c["NOISE_K"]), 4)
                sky_part = round_shift(_times(N_cur, c["SKY_K"]), 4)
                parallax = 1 if c["PARALLAX_K"] == 0 else off16 > _times(N_cur, c["PARALLAX_K"])
                consistent = 1 if c["CONS"] == 0 else \
                    ~k_known | (off16 >= _times(model, c["CONS"]))
                with m.If(floor_j):
                    m.d.sync += [rs.d.eq(Mux(off > 0, off, 0) + sig + noise_part),
                                 rs.en.eq(parallax & consistent)]
                with m.Else():
                    m.d.sync += [rs.d.eq(sig + sky_part), rs.en.eq(c["MOTION"])]
                m.next = "ROT"

            # results of the row, then the gate of row j + 2
            with m.State("ROT"):
                m.d.comb += mul(c["X0"], beta)
                m.d.sync += rs.step.eq(beta << 1)
                m.next = after_mul("ROT2")
            with m.State("ROT2"):
                m.d.sync += rs.rot0.eq(prod)
                m.next = "PUSH"
            with m.State("PUSH"):
                m.d.comb += self.results.valid.eq(1)
                with m.If(self.results.ready):
                    with m.If(jj + 2 < H):
                        m.next = "GATE"
                    with m.Else():
                        m.next = "NEXT"

            # -- frame end: rho and K of the frame
            with m.State("FRAME_END"):
                with m.If(yd > 0):
                    m.d.comb += divide(yn << 12, yd, RHO_BITS)
                    m.next = "WAIT_YAW"
                with m.Else():
                    m.next = "SPEED"
            with m.State("WAIT_YAW"):
                with m.If(div.done):
                    m.d.sync += [R_prev.eq(saturate(div.q, RHO_BITS)), self.rho_known.eq(1)]
                    m.next = "SPEED"
            with m.State("SPEED"):
                with m.If(kd > 0):
                    m.d.comb += divide(kn << 20, kd, w["K"] - 1)
                    m.next = "WAIT_SPEED"
                with m.Else():
                    m.d.sync += [self.speed_known.eq(0), self.estimate.eq(1),
                                 yn.eq(0), yd.eq(0), kn.eq(0), kd.eq(0)]
                    m.next = "FRAME_START"
            with m.State("WAIT_SPEED"):
                with m.If(div.done):
                    m.d.sync += [K.eq(div.q), self.speed_known.eq(1), self.estimate.eq(1),
                                 yn.eq(0), yd.eq(0), kn.eq(0), kd.eq(0)]
                    m.next = "FRAME_START"

            # -- the multiplier's wait states (the operands, then the partial products)
            for target in mul_targets:
                for k in range(1, MUL_LATENCY):
                    with m.State(f"{target}_MUL_WAIT_{k}"):
                        m.next = (target if k == MUL_LATENCY - 1
                                  else f"{target}_MUL_WAIT_{k + 1}")
        return m
