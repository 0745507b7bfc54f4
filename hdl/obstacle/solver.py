"""Obstacle pipeline, row solver: slopes, rho, offsets, the next gates and the frame estimates.

A small one-hot sequencer (one register per state, no state to decode) with one shared
multiplier and one
:class:`~ridgeflow.hdl.arith.round_divider.RoundDivider`; it processes the rows of a frame in
order, one at a time, exactly as :class:`ridgeflow.golden.obstacle.model.IntegerObstacleModel`
does (see that class for the formulas and formats).

The multiplier is a four-stage pipeline (:data:`MUL_LATENCY` clocks from the state that
gives its operands to the state that reads ``prod``): the operands, which the sequencer
selects by one registered flag per state (not by decoding its state), are registered;
then the products of their 17-bit slices (one MULT18X18D each, nothing behind it); then
those of each slice of ``b`` summed; then the total.  A state that gives operands goes
to the state that reads the product through ``MUL_LATENCY - 1`` wait states
(:func:`RowSolver.elaborate`'s ``after_mul``); independent products go in on
consecutive clocks (``products``).

Every step of the sequencer's arithmetic is one register stage: the row constants
are read from the ROM into registers (with ``round_shift(S_j, 2)`` and the floor
flag stored beside ``S_j``); the gate's bounds, the enable's terms, the offset's
dividend, the noise sums' decay and the divisors' signs are registers behind the
state's registers, updated every clock and read when their inputs have been stable
long enough; rounded products (``prod12``) and quotients (``q_r``) are registered
before their clamps, which test the upper bits (LUTs, no comparators).
"""

import functools
import operator
from contextlib import contextmanager

from amaranth.hdl import Cat, Const, Module, Mux, Signal, Value, signed, unsigned
from amaranth.lib import data, stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.arith.fixed import round_shift, saturate
from ridgeflow.hdl.obstacle.gate import gate_params_layout, row_sums_layout
from ridgeflow.hdl.arith.round_divider import RoundDivider

__all__ = ["RowSolver", "row_results_layout", "residual_noise_layout", "MODE_FLOOR",
           "MODE_NO_FLOOR", "MODE_NONE", "MUL_LATENCY"]

#: Clocks from a state that gives the multiplier its operands to ``prod``.
MUL_LATENCY = 4
#: The slice of ``a`` and ``b`` each partial product takes (unsigned low slices, a signed
#: top one): every slice product is one 18 x 18 multiplier block.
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


def residual_noise_layout(w):
    """The residual noise sums of one row (from the threshold stage): ``a = sum
    max(-r', 0)`` and ``n`` over its valid pixels (``r'`` the residual, mirrored in rows
    without floor; 0 and 0 in rows that are not fitted), and ``first``: the frame's
    first row."""
    return data.StructLayout({"a": unsigned(w["ra"]), "n": unsigned(w["n"]), "first": 1})


class RowSolver(wiring.Component):
    """Process each row's sums into its results and the gate of the row two below.

    Per frame: a start step (the slope seed from the previous frame's ``rho``
    and the gates of rows 0 and 1), one step per row in order (floor rows:
    slope ``B``, running ``num``/``den``, ``rho``, ``beta``, offset, the yaw
    and speed sums; rows without floor, with ``sky_fit``: the same slope fit
    and no offset, else ``beta`` from the previous frame's ``rho``; every
    fitted row: the running noise sums (row ``j - 2``'s residual noise sums from
    ``rnoise`` when it lies on row ``j``'s side of the horizon) and ``N_j``, the
    normaliser ``d`` and
    the enable ``en`` from the noise and the last frame's ground model
    ``round_shift(K Sq_j^2, 20)``), and an end step (``rho`` and ``K`` of the
    frame).

    Latency: a floor row's results and next gate are ready about 170 clocks
    after its sums (measured: 99-170 at 128x96; four divisions of 20, 24, 13 and 15
    quotient bits, about 22 products of four clocks each, several of them on consecutive clocks, and the
    hand-overs; rows without floor and untrusted rows take less); a frame's estimates
    about 65 clocks after its last row.  Throughput: one row at a time; the input side waits for the
    gates, so rows narrower than the solver's step time run below one pixel per
    clock (the output stays exact).

    Members
    -------
    sums : In(stream.Signature(row_sums_layout(w)))
    rnoise : In(stream.Signature(residual_noise_layout(w)))
        One item per row that left the threshold stage, in order; row ``j``'s step
        takes row ``j - 2``'s (from row 2 of a frame on, after dropping the last
        frame's two last rows, which come before the item marked ``first``).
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
            "rnoise": In(stream.Signature(residual_noise_layout(widths))),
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
        # jj + 2 and jj's tests, registered with jj (FRAME_START, NEXT)
        jj2 = Signal(range(H + 5))
        jj_neg = Signal()                        # jj < 0
        jj_end = Signal()                        # jj == H
        jj_more = Signal()                       # jj + 2 < H: a gate to give
        jj_ge2 = Signal()                        # jj >= 2: row jj - 2's residual to take
        m.d.comb += [port_j.addr.eq(jj), port_j2.addr.eq(jj2)]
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
        # stage 1: the operands the state selected; stage 2: the products of their
        # 17-bit slices (one multiplier block each, nothing after it); stage 3: the
        # products of each slice of b summed over a's slices, a * b_k; stage 4: their
        # sum.  a * b = sum_k a * b_k 2^(17 k) = sum_k sum_i a_i b_k 2^(17 (i + k)),
        # slices unsigned but the top ones, which carry the signs.
        a_r = Signal.like(mul_a)
        b_r = Signal.like(mul_b)
        m.d.sync += [a_r.eq(mul_a), b_r.eq(mul_b)]

        def slices(value, n):
            out = []
            for lo in range(0, n, MUL_SLICE):
                hi = min(lo + MUL_SLICE, n)
                top = hi == n
                out.append((value[lo:hi].as_signed() if top
                            else Cat(value[lo:hi], Const(0, 1)).as_signed(), lo))
            return out
        na, nb = w["mul_a"], w["mul_b"]
        partials = []
        for k, (piece, lo) in enumerate(slices(b_r, nb)):
            terms = []
            for i, (a_piece, a_lo) in enumerate(slices(a_r, na)):
                sp = Signal(signed(a_piece.shape().width + piece.shape().width),
                            name=f"sp{i}_{k}")
                m.d.sync += sp.eq(a_piece * piece)
                terms.append((sp, a_lo))
            pp = Signal(signed(na + piece.shape().width), name=f"pp{k}")
            m.d.sync += pp.eq(sum((t << s for t, s in terms[1:]), terms[0][0] << terms[0][1]))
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

        # The sequencer is one-hot: one register per state, ``sel[X]``, high exactly
        # while it is in state X (set by every transition into X, :func:`go`, which
        # clears the state it leaves; FRAME_START's is 1 at reset, the others 0), and a
        # state's statements are those of ``m.If(sel[X])``: no state register to
        # decode (a binary one, 7 bits for about 100 states, would put two LUT levels and
        # a wide fan-out before every enable).  The operands of the multiplier and
        # the divider are an AND-OR of the same selects before a_r, b_r and the
        # divider's operand registers.
        sel = {}
        mul_ops = {}                           # state -> (a, b)
        div_ops = {}                           # state -> (n, d, qbits)
        current = []
        defined = []

        def sel_of(name):
            if name not in sel:
                sel[name] = Signal(init=int(name == "FRAME_START"), name=f"sel_{name}")
            return sel[name]

        @contextmanager
        def state(name):
            assert name not in defined, name
            defined.append(name)
            with m.If(sel_of(name)):
                current.append(name)
                yield
                current.pop()

        @contextmanager
        def sequencer():
            yield
            missing = set(sel) - set(defined)
            assert not missing, f"transitions into undefined states {sorted(missing)}"

        def go(target):
            m.d.sync += [sel_of(current[-1]).eq(0), sel_of(target).eq(1)]

        def mul(a, b):
            assert current[-1] not in mul_ops, current[-1]
            mul_ops[current[-1]] = (a, b)
            return []

        def divide(n, d, qbits):
            assert current[-1] not in div_ops, current[-1]
            div_ops[current[-1]] = (n, d, qbits)
            return [div.start.eq(1)]

        mul_targets = {}

        def after_mul(target, extra=0):
            """The next state of one that gives the multiplier operands: ``target``
            after ``MUL_LATENCY - 1`` wait states, when ``prod`` holds the product
            (``extra`` more: ``prod12`` and the other registers after ``prod``)."""
            waits = MUL_LATENCY - 1 + extra
            assert waits >= 0 and mul_targets.setdefault(target, waits) == waits, target
            return f"{target}_MUL_WAIT_1" if waits else target

        def products(prefix, steps, then):
            """Independent products on consecutive clocks: state ``{prefix}_{k}`` gives
            the operands of ``steps[k]`` (``(a, b, read, extra)``: ``read(prod)`` the
            sync statements of its product, ``extra`` more statements of that state)
            and reads the product of ``steps[k - MUL_LATENCY]``; ``then()`` after the
            last product (its statements, the next state included)."""
            n = len(steps) + MUL_LATENCY
            for k in range(n):
                with state(f"{prefix}_{k}"):
                    if k < len(steps):
                        a, b, _, extra = steps[k]
                        m.d.comb += mul(a, b)
                        m.d.sync += extra
                    if k >= MUL_LATENCY:
                        m.d.sync += steps[k - MUL_LATENCY][2](prod)
                    if k == n - 1:
                        then()
                    else:
                        go(f"{prefix}_{k + 1}")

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
        floor_m2 = Signal()                        # row j-2 has floor (j-1 before row j's NOISE)
        started = Signal()                         # a row of this frame was processed
        # row j-2's residual noise sums, whether there are any, whether this frame's
        # first row's item has been taken
        r_a = Signal(unsigned(w["ra"]))
        r_n = Signal(unsigned(w["n"]))
        r_have = Signal()
        r_synced = Signal()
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
        # The divider's quotient, done and busy registered: the states that wait for a
        # division clamp q_r (no negation before the clamp in one clock).
        q_r = Signal.like(div.q)
        done_r = Signal()
        busy_r = Signal()
        m.d.sync += [q_r.eq(div.q), done_r.eq(div.done), busy_r.eq(div.busy)]
        # The row's enough-valid-pixels test (sums: from IDLE on).
        na_ok = Signal()
        m.d.sync += na_ok.eq(sums.na >= c["N_MIN"])
        # The offset's dividend (prod: OFF2 reads it one clock after the product).
        off_n = Signal(signed(max(w["SV"] + 13, prod.shape().width) + 1))
        m.d.sync += off_n.eq((csv << 13) - prod)
        # Whether the running noise sums hold a pixel (nsb changes only in NOISE).
        nsb_pos = Signal()
        m.d.comb += nsb_pos.eq(nsb.any())
        # The noise sums' decay (nsa, nsb change only in NOISE, once per row).
        base_a = Signal.like(nsa)
        base_b = Signal.like(nsb)
        m.d.sync += [base_a.eq(0 if ns == 0 else nsa - (nsa >> ns)),
                     base_b.eq(0 if ns == 0 else nsb - (nsb >> ns))]
        # The gate of row j + 2, in four steps from gp.p (set in GATE_<MUL_LATENCY>; read
        # in GATE_ROT2, MUL_LATENCY + 3 clocks later), N_cur, jj and the row flags
        # (stable in the gate).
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
        # the floor's parallax share of the normaliser: max(off, 0) times 1, 1/2 or 1/4
        m.d.sync += off_sig.eq(round_shift(Mux(_positive(off), off, 0), c["PAR_SHIFT"])
                               + sig)
        off16 = off << 4
        after_off = "CAP0" if c["CAP"] else "YAW"
        k_pos = Signal()
        m.d.sync += k_pos.eq(_positive(K))
        if c["CAP"]:
            cap_thr = Signal(signed(w["model"] + c["CAP"].bit_length()))
            m.d.sync += cap_thr.eq(round_shift(_times(model, c["CAP"]), 2))
        consistent = Signal()
        if c["CONS"] == 0:
            m.d.comb += consistent.eq(1)
        else:
            cons_thr = Signal(signed(w["model"] + c["CONS"].bit_length()))
            m.d.sync += [cons_thr.eq(_times(model, c["CONS"])),
                         consistent.eq(~k_known | (off16 >= cons_thr))]

        with sequencer():
            # -- frame start: the slope seed, then the gates of rows 0 and 1
            with state("FRAME_START"):
                m.d.sync += [jj.eq(-2), jj2.eq(0), jj_neg.eq(1), jj_end.eq(H == -2),
                             jj_more.eq(0 < H), off_p.eq(0), started.eq(0), N_cur.eq(c["NOISE_SEED"]),
                             nsa.eq(0), nsb.eq(0), k_known.eq(self.speed_known),
                             jj_ge2.eq(0), r_synced.eq(0)]
                m.d.comb += mul(R_prev, c["SEED_DEN"])
                with m.If(self.rho_known):
                    go(after_mul("SEED", extra=1))
                with m.Else():
                    m.d.sync += [num.eq(0), den.eq(0), R_cur.eq(0)]
                    go("WAIT")
            with state("SEED"):
                # round_div(round_shift(R SD, 12) << 12, SD) == R when SD > 2^12 (checked).
                m.d.sync += [num.eq(prod12), den.eq(c["SEED_DEN"]), R_cur.eq(R_prev)]
                go("WAIT")
            with state("WAIT"):                      # the ROM reads the new row
                with m.If(jj_neg):
                    go("WAIT2_GATE_0")
                with m.Elif(jj_end):
                    go("FRAME_END")
                with m.Else():
                    go("WAIT2_IDLE")
            for target in ("GATE_0", "IDLE"):          # the ROM's outputs are registered
                with state(f"WAIT2_{target}"):
                    go(target)

            # -- the gate of row j + 2 from off_p, R_cur and the noise N_j
            # (the prior and the slope's product on consecutive clocks; GATE_B reads
            # prod12 of the second)
            products("GATE", [
                (Q2, off_p, lambda p: [gp.p.eq(round_shift(p, c["Q_F"]))], []),
                (S2, R_cur, lambda p: [], []),
            ], lambda: go("GATE_B"))
            with state("GATE_B"):
                m.d.sync += gp.bp.eq(_saturate(prod12, B_BITS))
                go("GATE_ROT")
            with state("GATE_ROT"):
                m.d.comb += mul(c["X0"], gp.bp)
                go(after_mul("GATE_ROT2"))
            with state("GATE_ROT2"):
                # the bounds: MUL_LATENCY + 3 clocks after gp.p (4 needed)
                m.d.sync += [gp.rot0.eq(prod), gp.lo.eq(g_lo), gp.hi.eq(g_hi)]
                go("GATE_PUSH")
            with state("GATE_PUSH"):
                m.d.comb += self.params.valid.eq(1)
                with m.If(self.params.ready):
                    go("NEXT")

            with state("NEXT"):
                m.d.sync += [jj.eq(jj + 1), jj2.eq(jj2 + 1), jj_neg.eq(jj + 1 < 0),
                             jj_end.eq(jj + 1 == H), jj_more.eq(jj + 3 < H),
                             jj_ge2.eq(jj + 1 >= 2)]
                go("WAIT")

            # -- a row's sums
            with state("IDLE"):
                m.d.comb += self.sums.ready.eq(1)
                with m.If(self.sums.valid):
                    m.d.sync += sums.eq(self.sums.payload)
                    go("RN")
            # row j-2's residual noise sums (none before row 2; the last frame's two
            # last rows dropped first)
            with state("RN"):
                def fit_or_not():
                    with m.If(floor_j | sky_fit):
                        go("F_0")
                    with m.Else():
                        m.d.sync += off_p.eq(0)
                        go("NF0")
                item = self.rnoise.payload
                with m.If(~jj_ge2):
                    m.d.sync += r_have.eq(0)
                    fit_or_not()
                with m.Else():
                    m.d.comb += self.rnoise.ready.eq(1)
                    with m.If(self.rnoise.valid & (r_synced | item.first)):
                        m.d.sync += [r_a.eq(item.a), r_n.eq(item.n), r_have.eq(1),
                                     r_synced.eq(1)]
                        fit_or_not()

            # rows without floor, not fitted: beta from the previous frame's rho
            with state("NF0"):
                m.d.comb += mul(S, R_prev)
                m.d.sync += [rs.mode.eq(Mux(self.rho_known, MODE_NO_FLOOR, MODE_NONE)),
                             rs.en.eq(1), rs.off.eq(0), rs.d.eq(sig),
                             floor_m2.eq(last_floor), last_floor.eq(0), started.eq(1)]
                go(after_mul("NF1", extra=1))
            with state("NF1"):
                m.d.sync += beta.eq(_saturate(prod12, B_BITS))
                go("ROT")

            # fitted rows (every floor row; rows without floor too with sky_fit): the five
            # products of the fit on consecutive clocks
            def fit_done():
                m.d.sync += SS.eq(prod)
                with m.If(trusted):
                    go("DIV_B")
                with m.Else():
                    go("DIV_R")
            products("F", [
                (n_s, sums.sxv, lambda p: [t.eq(p)],
                 [num.eq(num - (num >> ds)), den.eq(den - (den >> ds)),
                  trusted.eq(sums.n >= c["N_MIN"])]),
                (sums.sx, sums.sv, lambda p: [sn.eq(t - p)], []),
                (n_s, sums.sxx, lambda p: [t.eq(p)], []),
                (sums.sx, sums.sx, lambda p: [sd.eq(t - p)], []),
                (S, S, lambda p: [], []),
            ], fit_done)
            with state("DIV_B"):
                m.d.comb += divide(sn << 13, sd, B_BITS)
                go("WAIT_B")
            with state("WAIT_B"):
                with m.If(done_r):
                    m.d.sync += B.eq(_saturate(q_r, B_BITS))
                    go("NB")
            # n B, then n SS on the next clock; S (n B) as soon as n B is there
            with state("NB"):
                m.d.comb += mul(n_s, B)
                go("NB_1")
            with state("NB_1"):
                m.d.comb += mul(n_s, SS)
                go(after_mul("NBS", extra=-1))
            with state("NBS"):                       # prod = n B
                m.d.comb += mul(S, prod)
                go("NSS")
            with state("NSS"):                       # prod = n SS
                m.d.sync += [nSS.eq(prod), den.eq(den + prod)]
                go(after_mul("NBS2", extra=-1))
            with state("NBS2"):                      # prod = S n B
                m.d.sync += [nBS.eq(prod), num.eq(num + prod)]
                go("DIV_R")
            with state("DIV_R"):
                # R = 0 unless den > 0: the division runs anyway (it ends for any
                # divisor), WAIT_R keeps its quotient only when den_pos.
                m.d.comb += divide(num << 12, den, RHO_BITS)
                go("WAIT_R")
            with state("WAIT_R"):
                with m.If(done_r):
                    m.d.sync += R_cur.eq(Mux(den_pos, _saturate(q_r, RHO_BITS), 0))
                    go("BETA")
            with state("BETA"):
                m.d.comb += mul(S, R_cur)
                go(after_mul("BETA2", extra=1))
            with state("BETA2"):
                m.d.sync += beta.eq(_saturate(prod12, B_BITS))
                with m.If(floor_j):
                    go("OFF")
                with m.Else():
                    m.d.sync += [off.eq(0), off_p.eq(0), rs.mode.eq(MODE_NO_FLOOR),
                                 rs.off.eq(0)]
                    go("NOISE")
            with state("OFF"):
                m.d.comb += mul(beta, csx)
                go(after_mul("OFF2", extra=1))
            with state("OFF2"):
                # trusted, or enough valid pixels to use them all
                with m.If(trusted | na_ok):
                    m.d.comb += divide(off_n, cn << 13, OFF_BITS)
                    go("WAIT_OFF")
                with m.Else():
                    m.d.sync += off.eq(_saturate(sums.p, OFF_BITS))
                    go(after_off)
            with state("WAIT_OFF"):
                with m.If(done_r):
                    m.d.sync += off.eq(_saturate(q_r, OFF_BITS))
                    go(after_off)
            if c["CAP"]:
                # the offset capped at CAP/4 times the last frame's ground model (K > 0)
                with state("CAP0"):
                    m.d.comb += mul(Sq, Sq)
                    go(after_mul("CAP1"))
                with state("CAP1"):
                    m.d.comb += mul(prod, K)
                    go(after_mul("CAP2"))
                with state("CAP2"):
                    m.d.sync += model.eq(round_shift(prod, 20))
                    go("CAP3")
                with state("CAP3"):                  # cap_thr: one clock after model
                    go("CAP4")
                with state("CAP4"):
                    with m.If(k_known & k_pos & (off > cap_thr)):
                        m.d.sync += off.eq(cap_thr)
                    go("YAW")
            with state("YAW"):
                m.d.sync += [rs.mode.eq(MODE_FLOOR), rs.off.eq(off), off_p.eq(off)]
                m.d.comb += mul(Sq, Sq)
                with m.If(trusted & (off <= c["OFF_MAX"])):
                    m.d.sync += [yn.eq(yn + nBS), yd.eq(yd + nSS)]
                    go("K0")
                with m.Else():
                    go("NOISE")
            # the speed sums: Sq^2 (from YAW) and n off on consecutive clocks, then
            # Sq^2 (n off) and Sq^4 on consecutive clocks, then n Sq^4
            with state("K0"):
                m.d.comb += mul(n_s, off)
                go(after_mul("K1", extra=-1))
            with state("K1"):                        # prod = Sq^2
                m.d.sync += Sq2.eq(prod)
                go("K1B")
            with state("K1B"):                       # prod = n off
                m.d.comb += mul(Sq2, prod)
                go("K2")
            with state("K2"):
                m.d.comb += mul(Sq2, Sq2)
                go(after_mul("K3", extra=-1))
            with state("K3"):                        # prod = Sq^2 n off
                m.d.sync += kn.eq(kn + prod)
                go("K4")
            with state("K4"):                        # prod = Sq^4
                m.d.comb += mul(n_s, prod)
                go(after_mul("K5"))
            with state("K5"):
                m.d.sync += kd.eq(kd + prod)
                go("NOISE")

            # the noise of the row: running sums (restarted at the horizon), N_j; its
            # division runs while the multiplier gives the ground model (CONS1-3)
            with state("NOISE"):
                add = r_have & (floor_m2 == floor_j)
                m.d.sync += [nsa.eq(Mux(crossed, 0, base_a) + Mux(add, r_a, 0)),
                             nsb.eq(Mux(crossed, 0, base_b) + Mux(add, r_n, 0)),
                             floor_m2.eq(last_floor), last_floor.eq(floor_j), started.eq(1)]
                go("NOISE2")
            with state("NOISE2"):
                with m.If(nsb_pos):
                    m.d.comb += divide(nsa << (c["N_F"] + 1), nsb, N_DIV)
                go("CONS1")
            # the row's normaliser and whether it may have candidates
            with state("CONS1"):
                m.d.comb += mul(Sq, Sq)
                go(after_mul("CONS2"))
            with state("CONS2"):
                m.d.comb += mul(prod, K)
                go(after_mul("CONS3"))
            with state("CONS3"):
                m.d.sync += model.eq(round_shift(prod, 20))
                go("WAIT_N")
            with state("WAIT_N"):                  # the noise division (busy_r since CONS2)
                with m.If(~nsb_pos):
                    m.d.sync += N_cur.eq(c["NOISE_SEED"])
                    go("ENABLE_W")
                with m.Elif(~busy_r):
                    m.d.sync += N_cur.eq(_saturate(q_r, N_DIV))
                    go("ENABLE_W")
            with state("ENABLE_W"):                # noise_part, sky_part, par_thr; consistent
                go("ENABLE")
            with state("ENABLE"):
                parallax = 1 if c["PARALLAX_K"] == 0 else off16 > par_thr
                with m.If(floor_j):
                    m.d.sync += [rs.d.eq(off_sig + noise_part),
                                 rs.en.eq(parallax & consistent)]
                with m.Else():
                    m.d.sync += [rs.d.eq(sig + sky_part), rs.en.eq(c["MOTION"])]
                go("ROT")

            # results of the row, then the gate of row j + 2
            with state("ROT"):
                m.d.comb += mul(c["X0"], beta)
                m.d.sync += rs.step.eq(beta << 1)
                go(after_mul("ROT2"))
            with state("ROT2"):
                m.d.sync += rs.rot0.eq(prod)
                go("PUSH")
            with state("PUSH"):
                m.d.comb += self.results.valid.eq(1)
                with m.If(self.results.ready):
                    with m.If(jj_more):
                        go("GATE_0")
                    with m.Else():
                        go("NEXT")

            # -- frame end: rho and K of the frame
            with state("FRAME_END"):
                with m.If(yd_pos):
                    m.d.comb += divide(yn << 12, yd, RHO_BITS)
                    go("WAIT_YAW")
                with m.Else():
                    go("SPEED")
            with state("WAIT_YAW"):
                with m.If(done_r):
                    m.d.sync += [R_prev.eq(_saturate(q_r, RHO_BITS)), self.rho_known.eq(1)]
                    go("SPEED")
            with state("SPEED"):
                with m.If(kd_pos):
                    m.d.comb += divide(kn << 20, kd, w["K"] - 1)
                    go("WAIT_SPEED")
                with m.Else():
                    m.d.sync += [self.speed_known.eq(0), self.estimate.eq(1),
                                 yn.eq(0), yd.eq(0), kn.eq(0), kd.eq(0)]
                    go("FRAME_START")
            with state("WAIT_SPEED"):
                with m.If(done_r):
                    m.d.sync += [K.eq(q_r), self.speed_known.eq(1), self.estimate.eq(1),
                                 yn.eq(0), yd.eq(0), kn.eq(0), kd.eq(0)]
                    go("FRAME_START")

            # -- the multiplier's wait states (the operands, the partial products, and
            # for extra > 0 the registers after prod)
            for target, waits in mul_targets.items():
                for k in range(1, waits + 1):
                    with state(f"{target}_MUL_WAIT_{k}"):
                        go(target if k == waits else f"{target}_MUL_WAIT_{k + 1}")

        def select(ops, k):
            """The k-th operand of the states in ops, by their selects (0 in no such state)."""
            terms = [Mux(sel_of(name), Value.cast(v[k]), 0) for name, v in ops.items()]
            return functools.reduce(operator.or_, terms)
        m.d.comb += [mul_a.eq(select(mul_ops, 0)), mul_b.eq(select(mul_ops, 1)),
                     div.n.eq(select(div_ops, 0)), div.d.eq(select(div_ops, 1)),
                     div.qbits.eq(select(div_ops, 2))]
        return m
