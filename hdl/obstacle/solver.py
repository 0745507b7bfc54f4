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

from amaranth.hdl import Cat, Const, Module, Mux, Signal, Value, signed, unsigned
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


def _saturate(value, bits):
    """:func:`~ridgeflow.hdl.arith.fixed.saturate` without comparators: a value fits
    ``bits`` bits when the bits from ``bits - 1`` up are all equal (signed) or all zero
    (unsigned), a tree of LUTs instead of two carry chains of the value's width."""
    value = Value.cast(value)
    shape = value.shape()
    if shape.width <= bits - (0 if shape.signed else 1):
        return saturate(value, bits)
    top = value[bits - 1:]
    lo, hi = Const(-(1 << (bits - 1)), signed(bits)), Const((1 << (bits - 1)) - 1, signed(bits))
    if shape.signed:
        fits = top.all() | ~top.any()
        return Mux(fits, value[:bits].as_signed(), Mux(value[-1], lo, hi))
    return Mux(~top.any(), value[:bits].as_signed(), hi)


def _positive(value):
    """``value > 0`` without a carry chain: a non-negative value with a bit set."""
    value = Value.cast(value)
    if not value.shape().signed:
        return value.any()
    return ~value[-1] & value.any()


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
        # Each word: S_j, Q_j, round_shift(S_j, 2) and the floor flag S_j > S_MIN
        # (computed here, not behind the block RAM's output).
        sw, qw = w["S"], w["Q"]
        rom_w = 2 * sw + qw + 1
        smask = (1 << sw) - 1
        init = [(int(s) & smask) | (int(q) << sw) | ((((int(s) + 2) >> 2) & smask) << (sw + qw))
                | (int(int(s) > c["S_MIN"]) << (2 * sw + qw))
                for s, q in zip(c["S"], c["Q"])]
        m.submodules.rom = rom = Memory(shape=unsigned(rom_w), depth=H, init=init)
        port_j = rom.read_port()
        port_j2 = rom.read_port()
        jj = Signal(range(-2, H + 3))            # row being processed (-2, -1: frame start)
        m.d.comb += [port_j.addr.eq(jj), port_j2.addr.eq(jj + 2)]
        # The ROM's outputs registered (every clock): valid two clocks after jj changes
        # (NEXT -> WAIT -> WAIT2).
        S = Signal(signed(sw))
        S2 = Signal(signed(sw))
        Q2 = Signal(unsigned(qw))
        Sq = Signal(signed(sw))
        floor_j = Signal()
        floor_j2 = Signal()
        m.d.sync += [S.eq(port_j.data[:sw]), Sq.eq(port_j.data[sw + qw:2 * sw + qw]),
                     floor_j.eq(port_j.data[-1]),
                     S2.eq(port_j2.data[:sw]), Q2.eq(port_j2.data[sw:sw + qw]),
                     floor_j2.eq(port_j2.data[-1])]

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
        # prod rounded by 2^12, registered: a state that reads it waits one clock more
        # (after_mul(..., extra=1)) and saturates it there (no adder before the clamp).
        prod12 = Signal(signed(prod.shape().width - 11))
        m.d.sync += prod12.eq(round_shift(prod, 12))
        N_DIV = w["N"] + 1                         # the noise's quotient (saturated to u14)
        m.submodules.div = div = RoundDivider(w["div_n"], w["div_d"], w["div_q"],
                                               (B_BITS, RHO_BITS, OFF_BITS, w["K"] - 1, N_DIV))

        def mul(a, b):
            return [mul_a.eq(a), mul_b.eq(b)]

        def divide(n, d, qbits):
            return [div.start.eq(1), div.n.eq(n), div.d.eq(d), div.qbits.eq(qbits)]

        mul_targets = {}

        def after_mul(target, extra=0):
            """The next state of one that gives the multiplier operands: ``target``
            after ``MUL_LATENCY - 1`` wait states, when ``prod`` holds the product
            (``extra`` more: ``prod12`` and the other registers after ``prod``)."""
            waits = MUL_LATENCY - 1 + extra
            assert mul_targets.setdefault(target, waits) == waits, target
            return f"{target}_MUL_WAIT_1"

        def products(prefix, steps, then):
            """Independent products on consecutive clocks: state ``{prefix}_{k}`` gives
            the operands of ``steps[k]`` (``(a, b, read, extra)``: ``read(prod)`` the
            sync statements of its product, ``extra`` more statements of that state)
            and reads the product of ``steps[k - MUL_LATENCY]``; ``then()`` after the
            last product (its statements, m.next included)."""
            n = len(steps) + MUL_LATENCY
            for k in range(n):
                with m.State(f"{prefix}_{k}"):
                    if k < len(steps):
                        a, b, _, extra = steps[k]
                        m.d.comb += mul(a, b)
                        m.d.sync += extra
                    if k >= MUL_LATENCY:
                        m.d.sync += steps[k - MUL_LATENCY][2](prod)
                    if k == n - 1:
                        then()
                    else:
                        m.next = f"{prefix}_{k + 1}"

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
        cn = Mux(trusted, sums.n, sums.na)
        csx = Mux(trusted, sums.sx, sums.sxa)
        csv = Mux(trusted, sums.sv, sums.sva)
        ds, ns = c["DECAY_SHIFT"], c["NOISE_SHIFT"]
        sig = c["SIG"]
        sky_fit = c["SKY_FIT"]
        crossed = started & (floor_j != last_floor)   # the horizon lies between j-1 and j

        # ---- registers behind the state's registers (updated every clock) ---------
        # Each is valid one clock after its inputs are, and the sequencer reads it
        # only when its inputs have been stable long enough (noted at each).
        # The divisors' signs: den (DIV_R's division starts regardless; WAIT_R reads
        # den_pos, many clocks after den's last change), yd and kd (FRAME_END, SPEED:
        # many clocks after the last row's YAW and K5).
        den_pos = Signal()
        yd_pos = Signal()
        kd_pos = Signal()
        m.d.sync += [den_pos.eq(_positive(den)), yd_pos.eq(_positive(yd)),
                     kd_pos.eq(_positive(kd))]
        # The row's enough-valid-pixels test (sums: from IDLE on).
        na_ok = Signal()
        m.d.sync += na_ok.eq(sums.na >= c["N_MIN"])
        # The offset's dividend (prod: OFF2 reads it one clock after the product).
        off_n = Signal(signed(max(w["SV"] + 13, prod.shape().width) + 1))
        m.d.sync += off_n.eq((csv << 13) - prod)
        # The noise sums' decay (nsa, nsb change only in NOISE, once per row).
        base_a = Signal.like(nsa)
        base_b = Signal.like(nsb)
        m.d.sync += [base_a.eq(0 if ns == 0 else nsa - (nsa >> ns)),
                     base_b.eq(0 if ns == 0 else nsb - (nsb >> ns))]
        # The gate of row j + 2, in four steps from gp.p (set in GATE_P; read in
        # GATE_ROT2, six clocks later), N_cur, jj and the row flags (stable in the gate).
        dp = Signal(signed(w["P"] + 2))
        ng = Signal.like(N_cur)
        m.d.sync += [dp.eq(Mux(_positive(gp.p), gp.p, 0) + sig),
                     # N_{j-2} for the gate of row j+2 only on the same side of the horizon
                     ng.eq(Mux(~jj[-1] & (floor_j == floor_j2), N_cur, c["NOISE_SEED"]))]
        below = Signal(signed(dp.shape().width + c["GATE_LO"].bit_length()))
        above = Signal(signed(dp.shape().width + c["GATE_HI"].bit_length()))
        wide = Signal(unsigned(ng.shape().width + c["GATE_N"].bit_length()))
        m.d.sync += [below.eq(_times(dp, c["GATE_LO"])), above.eq(_times(dp, c["GATE_HI"])),
                     wide.eq(_times(ng, c["GATE_N"]))]
        lo_abs = Signal(signed(max(below.shape().width, wide.shape().width + 1)))
        hi_abs = Signal.like(above)
        m.d.sync += [lo_abs.eq(Mux(wide > below, wide, below)), hi_abs.eq(above)]
        g_lo = Signal.like(gp.lo)
        g_hi = Signal.like(gp.hi)
        m.d.sync += [g_lo.eq(Mux(floor_j2, -lo_abs, -hi_abs)),
                     g_hi.eq(Mux(floor_j2, hi_abs, lo_abs))]
        # The enable's terms: from N_cur (read in ENABLE, two clocks after N_cur is
        # set), model (three clocks after CONS3) and off (set well before).
        noise_part = Signal(unsigned(w["N"] + c["NOISE_K"].bit_length()))
        sky_part = Signal(unsigned(w["N"] + c["SKY_K"].bit_length()))
        par_thr = Signal(unsigned(w["N"] + c["PARALLAX_K"].bit_length()))
        m.d.sync += [noise_part.eq(round_shift(_times(N_cur, c["NOISE_K"]), 4)),
                     sky_part.eq(round_shift(_times(N_cur, c["SKY_K"]), 4)),
                     par_thr.eq(_times(N_cur, c["PARALLAX_K"]))]
        off_sig = Signal(signed(w["OFF"] + 1))
        m.d.sync += off_sig.eq(Mux(_positive(off), off, 0) + sig)
        off16 = off << 4
        consistent = Signal()
        if c["CONS"] == 0:
            m.d.comb += consistent.eq(1)
        else:
            cons_thr = Signal(signed(w["model"] + c["CONS"].bit_length()))
            m.d.sync += [cons_thr.eq(_times(model, c["CONS"])),
                         consistent.eq(~k_known | (off16 >= cons_thr))]

        with m.FSM(init="FRAME_START"):
            # -- frame start: the slope seed, then the gates of rows 0 and 1
            with m.State("FRAME_START"):
                m.d.sync += [jj.eq(-2), off_p.eq(0), started.eq(0), N_cur.eq(c["NOISE_SEED"]),
                             nsa.eq(0), nsb.eq(0), k_known.eq(self.speed_known)]
                m.d.comb += mul(R_prev, c["SEED_DEN"])
                with m.If(self.rho_known):
                    m.next = after_mul("SEED", extra=1)
                with m.Else():
                    m.d.sync += [num.eq(0), den.eq(0), R_cur.eq(0)]
                    m.next = "WAIT"
            with m.State("SEED"):
                # round_div(round_shift(R SD, 12) << 12, SD) == R when SD > 2^12 (checked).
                m.d.sync += [num.eq(prod12), den.eq(c["SEED_DEN"]), R_cur.eq(R_prev)]
                m.next = "WAIT"
            with m.State("WAIT"):                      # the ROM reads the new row
                with m.If(jj < 0):
                    m.next = "WAIT2_GATE"
                with m.Elif(jj == H):
                    m.next = "FRAME_END"
                with m.Else():
                    m.next = "WAIT2_IDLE"
            for target in ("GATE", "IDLE"):            # the ROM's outputs are registered
                with m.State(f"WAIT2_{target}"):
                    m.next = target

            # -- the gate of row j + 2 from off_p, R_cur and the noise N_j
            with m.State("GATE"):
                m.d.comb += mul(Q2, off_p)
                m.next = after_mul("GATE_P")
            with m.State("GATE_P"):
                m.d.sync += gp.p.eq(round_shift(prod, c["Q_F"]))
                m.d.comb += mul(S2, R_cur)
                m.next = after_mul("GATE_B", extra=1)
            with m.State("GATE_B"):
                m.d.sync += gp.bp.eq(_saturate(prod12, B_BITS))
                m.next = "GATE_ROT"
            with m.State("GATE_ROT"):
                m.d.comb += mul(c["X0"], gp.bp)
                m.next = after_mul("GATE_ROT2")
            with m.State("GATE_ROT2"):
                # the bounds: 7 clocks after GATE_P (4 needed)
                m.d.sync += [gp.rot0.eq(prod), gp.lo.eq(g_lo), gp.hi.eq(g_hi),
                             gp.sky.eq(~floor_j2)]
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
                        m.next = "F_0"
                    with m.Else():
                        m.d.sync += off_p.eq(0)
                        m.next = "NF0"

            # rows without floor, not fitted: beta from the previous frame's rho
            with m.State("NF0"):
                m.d.comb += mul(S, R_prev)
                m.d.sync += [rs.mode.eq(Mux(self.rho_known, MODE_NO_FLOOR, MODE_NONE)),
                             rs.en.eq(1), rs.off.eq(0), rs.d.eq(sig),
                             last_floor.eq(0), started.eq(1)]
                m.next = after_mul("NF1", extra=1)
            with m.State("NF1"):
                m.d.sync += beta.eq(_saturate(prod12, B_BITS))
                m.next = "ROT"

            # fitted rows (every floor row; rows without floor too with sky_fit): the five
            # products of the fit on consecutive clocks
            def fit_done():
                m.d.sync += SS.eq(prod)
                with m.If(trusted):
                    m.next = "DIV_B"
                with m.Else():
                    m.next = "DIV_R"
            products("F", [
                (n_s, sums.sxv, lambda p: [t.eq(p)],
                 [num.eq(num - (num >> ds)), den.eq(den - (den >> ds)),
                  trusted.eq(sums.n >= c["N_MIN"])]),
                (sums.sx, sums.sv, lambda p: [sn.eq(t - p)], []),
                (n_s, sums.sxx, lambda p: [t.eq(p)], []),
                (sums.sx, sums.sx, lambda p: [sd.eq(t - p)], []),
                (S, S, lambda p: [], []),
            ], fit_done)
            with m.State("DIV_B"):
                m.d.comb += divide(sn << 13, sd, B_BITS)
                m.next = "WAIT_B"
            with m.State("WAIT_B"):
                with m.If(div.done):
                    m.d.sync += B.eq(_saturate(div.q, B_BITS))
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
                # R = 0 unless den > 0: the division runs anyway (it ends for any
                # divisor), WAIT_R keeps its quotient only when den_pos.
                m.d.comb += divide(num << 12, den, RHO_BITS)
                m.next = "WAIT_R"
            with m.State("WAIT_R"):
                with m.If(div.done):
                    m.d.sync += R_cur.eq(Mux(den_pos, _saturate(div.q, RHO_BITS), 0))
                    m.next = "BETA"
            with m.State("BETA"):
                m.d.comb += mul(S, R_cur)
                m.next = after_mul("BETA2", extra=1)
            with m.State("BETA2"):
                m.d.sync += beta.eq(_saturate(prod12, B_BITS))
                with m.If(floor_j):
                    m.next = "OFF"
                with m.Else():
                    m.d.sync += [off.eq(0), off_p.eq(0), rs.mode.eq(MODE_NO_FLOOR),
                                 rs.off.eq(0)]
                    m.next = "NOISE"
            with m.State("OFF"):
                m.d.comb += mul(beta, csx)
                m.next = after_mul("OFF2", extra=1)
            with m.State("OFF2"):
                # trusted, or enough valid pixels to use them all
                with m.If(trusted | na_ok):
                    m.d.comb += divide(off_n, cn << 13, OFF_BITS)
                    m.next = "WAIT_OFF"
                with m.Else():
                    m.d.sync += off.eq(_saturate(sums.p, OFF_BITS))
                    m.next = "YAW"
            with m.State("WAIT_OFF"):
                with m.If(div.done):
                    m.d.sync += off.eq(_saturate(div.q, OFF_BITS))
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

            # the noise of the row: running sums (restarted at the horizon), N_j; its
            # division runs while the multiplier gives the ground model (CONS1-3)
            with m.State("NOISE"):
                m.d.sync += [nsa.eq(Mux(crossed, 0, base_a) + Mux(trusted, sums.ne, 0)),
                             nsb.eq(Mux(crossed, 0, base_b) + Mux(trusted, sums.n, 0)),
                             last_floor.eq(floor_j), started.eq(1)]
                with m.If(~trusted):
                    m.d.sync += N_cur.eq(Mux(crossed, c["NOISE_SEED"], N_cur))
                m.next = "NOISE2"
            with m.State("NOISE2"):
                with m.If(trusted):                  # nsb >= N_MIN > 0
                    m.d.comb += divide(nsa << (c["N_F"] + 1), nsb, N_DIV)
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
                m.next = "WAIT_N"
            with m.State("WAIT_N"):                  # the noise division (busy since CONS1)
                with m.If(~trusted):
                    m.next = "ENABLE_W"
                with m.Elif(~div.busy):
                    m.d.sync += N_cur.eq(_saturate(div.q, N_DIV))
                    m.next = "ENABLE_W"
            with m.State("ENABLE_W"):                # noise_part, sky_part, par_thr; consistent
                m.next = "ENABLE"
            with m.State("ENABLE"):
                parallax = 1 if c["PARALLAX_K"] == 0 else off16 > par_thr
                with m.If(floor_j):
                    m.d.sync += [rs.d.eq(off_sig + noise_part),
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
                with m.If(yd_pos):
                    m.d.comb += divide(yn << 12, yd, RHO_BITS)
                    m.next = "WAIT_YAW"
                with m.Else():
                    m.next = "SPEED"
            with m.State("WAIT_YAW"):
                with m.If(div.done):
                    m.d.sync += [R_prev.eq(_saturate(div.q, RHO_BITS)), self.rho_known.eq(1)]
                    m.next = "SPEED"
            with m.State("SPEED"):
                with m.If(kd_pos):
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

            # -- the multiplier's wait states (the operands, the partial products, and
            # for extra > 0 the registers after prod)
            for target, waits in mul_targets.items():
                for k in range(1, waits + 1):
                    with m.State(f"{target}_MUL_WAIT_{k}"):
                        m.next = target if k == waits else f"{target}_MUL_WAIT_{k + 1}"
        return m
