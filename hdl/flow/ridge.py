"""The ridge estimator and the flow solution, with the row feedback loop.

Implements :func:`ridgeflow.golden.flow.ridge.ridge_flow_fixed` bit for bit, one pixel per
clock: for each tensor pixel T = (t1..t6) it gates on ``T1*T2 - T4^2``,
computes the residual sum of squares at thetaN (the raw flow of the pixel
directly above, fed back through a one-row line buffer; the preset on row 0), the
ridge term K, the regularised determinant and numerators, and divides them
with :class:`~ridgeflow.hdl.arith.divider.FlowDivider`.

Row feedback loop: the raw flow of pixel (y, x) leaves the loop
``loop_latency`` clock-enabled steps after (y, x) read thetaN, and is written
at column x of a :class:`~ridgeflow.hdl.stream.line_buffer.LineBuffer`
(``read_latency=2``, ``collision_free``: the block RAM's output goes straight
into a register), which pixel (y+1, x) reads ``width`` pixels later, so the
loop works under any input gaps and back-pressure as long as ``width >=
min_width`` (= loop latency plus the buffer's write-to-read latency,
:data:`ROW_BUFFER_LATENCY`; 27 for every configuration).  Rows
narrower than that, longer than ``max_width`` or of another length than the
row above raise :attr:`error` (sticky until a reset).

Latency: :attr:`latency` clocks at full rate (2 pre-loop stages, the loop,
the output register, and the input skid buffer).  Throughput: one pixel per
clock.  Multiplies are registered on both sides (operands and products) so
that Yosys can map them to DSP48 / MULT18X18 blocks; the constant multiply of
the ridge term K (:func:`ridge_k`) is built from shifts and adds instead.

Fixed-point formats: T signed 16 bit (3 fraction bits); thetaN s4.4; RSS 34
bit; K unsigned 16 bit; A1, A2 18 bit; det 36 bit; numerators 34 bit; raw
flow s4.6 (:func:`raw_flow_layout`).

Range guard: with ``clamped=True`` each output pixel also carries the flag
``clamped`` of :func:`ridgeflow.golden.flow.ridge.clamp_hit` (the clamp to
[flow_min, flow_max] limited u or v), from the dividers' own compares with
the bounds (``FlowDivider.clamped``): one register bit in each divider's
last stage and one in the output register, and an OR.

Confidence: with ``confidence=True`` each output pixel also carries the
4-bit code of :func:`ridgeflow.golden.flow.ridge.confidence_code`, ``clip(
bitlen(D) - bitlen(A1 + A2) + CONFIDENCE_OFFSET, 1, 15)`` (0 where ``D <=
0``): the trace ``A1 + A2`` is one adder in L7, and beside the divider two
priority encoders (:func:`~ridgeflow.hdl.arith.fixed.bit_length` of the
magnitude bits of D and of the trace: 35 and 18 for ``paper``) in its first
stage and the subtraction and saturation in its second, carried in 6 + 5 and
then 4 register bits per divider stage.  No latency.
"""

from amaranth.hdl import Cat, Const, Module, Mux, Signal, Value, signed, unsigned
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.arith.divider import FlowDivider
from ridgeflow.golden.flow.ridge import CONFIDENCE_BITS, CONFIDENCE_OFFSET
from ridgeflow.hdl.arith.fixed import bit_length, const_multiply, csd_digits
from ridgeflow.hdl.stream.line_buffer import LineBuffer
from ridgeflow.hdl.stream.pixel import pixel_signature
from ridgeflow.hdl.stream.skid_buffer import SkidBuffer

__all__ = ["RidgeFlow", "tensor_layout", "raw_flow_layout", "loop_latency", "min_width",
           "ridge_k"]

#: Write-to-read latency of the row feedback, in clock-enabled steps: thetaN is read
#: from the line buffer two steps before the loop uses it (``read_latency=2``), and a
#: write is visible to the reads of later clocks.
ROW_BUFFER_LATENCY = 3


def loop_latency(cfg) -> int:
    """Steps from reading thetaN to writing the raw flow back: 11 stages before
    the divider, and the divider (``FlowDivider.latency``)."""
    return 11 + cfg.quotient_bits + 2


def min_width(cfg) -> int:
    """Narrowest frame the row feedback loop supports."""
    return loop_latency(cfg) + ROW_BUFFER_LATENCY


def ridge_k(rss, cfg, stage=None, gate=None):
    """The ridge term ``K = min((max(rss, 0) * mul) >> shift, k_max)``, ``(mul, shift) =
    cfg.k_scale``, exactly as :func:`ridgeflow.golden.flow.ridge.ridge_flow_fixed` computes it.

    No multiplier: the product is built from shifts and adds
    (:func:`~ridgeflow.hdl.arith.fixed.const_multiply`; paper: ``73 r = 64 r + 8 r + r``), and only
    its low ``shift + k_max.bit_length()`` bits, all that an unclamped K needs.
    The clamp compares ``max(rss, 0)`` with the constant ``ceil((k_max + 1) *
    2**shift / mul)`` (``K > k_max`` exactly when ``max(rss, 0)`` reaches it), in
    parallel with the adders instead of after them.

    With ``stage``, the product is split at its lowest signed digit (paper:
    ``72 r`` = ``(8 r + r) << 3``, then ``+ r``) and ``stage`` registers the
    first part, ``max(rss, 0)``, the clamp's compare and ``gate`` in between:
    one carry chain per clock (and the compare's in parallel) for constants
    of up to three signed digits.

    Parameters
    ----------
    rss : value-like
        The residual sum of squares, a signed (or unsigned) integer.
    cfg : ridgeflow.golden.flow.config.FlowConfig
    stage : callable or None
        ``stage(fields)`` registers a dict of values (name -> value) and returns
        the registered ones; ``None`` (default): combinational.
    gate : value-like or None
        K is 0 where ``gate`` is 0 (``None``: no gate).

    Returns
    -------
    :class:`~amaranth.hdl.Value`
        K, ``unsigned(max(k_max.bit_length(), 1))``.  Combinational (latency 0)
        without ``stage``, one register stage (latency 1) with it.
    """
    mul, shift = cfg.k_scale
    kmax = cfg.k_max
    kbits = max(kmax.bit_length(), 1)
    width = shift + kbits
    rss = Value.cast(rss)
    # max(rss, 0), unsigned: the sign bit clears the others (no comparator).
    r = Mux(rss[-1], 0, rss[:-1]) if rss.shape().signed else rss
    limit = -(-((kmax + 1) << shift) // mul)
    gate = Const(1, 1) if gate is None else Value.cast(gate)
    if stage is None:
        kraw = const_multiply(r, mul, width=width)[shift:]
        clamp = r >= limit
    else:
        (low, sign), *_ = csd_digits(mul)
        rest = mul - (sign << low)
        fields = stage({"r": r, "hi": const_multiply(r, rest, width=width) if rest else
                        Const(0, width), "clamp": r >= limit, "gate": gate})
        r, gate, clamp = fields["r"], fields["gate"], fields["clamp"]
        lo_term = Cat(Const(0, low), r)[:width]
        total = fields["hi"] + lo_term if sign > 0 else fields["hi"] - lo_term
        kraw = total[:width][shift:]
    return Mux(gate, Mux(clamp, Const(kmax, kbits), kraw), 0)


def tensor_layout(cfg):
    """The six smoothed tensor elements t1..t6 (signed tensor_bits_y)."""
    return data.ArrayLayout(signed(cfg.tensor_bits_y), 6)


def raw_flow_layout(cfg, clamped=False, confidence=False):
    """Raw flow (u, v) in s4.F and its valid flag; with ``clamped``, also the flag
    that the clamp limited u or v; with ``confidence``, the pixel's confidence code
    (unsigned ``CONFIDENCE_BITS``)."""
    bits = cfg.intervals["flow"].bits
    fields = {"u": signed(bits), "v": signed(bits), "valid": 1}
    if clamped:
        fields["clamped"] = 1
    if confidence:
        fields["confidence"] = CONFIDENCE_BITS
    return data.StructLayout(fields)


class RidgeFlow(wiring.Component):
    """Ridge estimator + flow solution of one configuration.

    Parameters
    ----------
    config : ridgeflow.golden.flow.config.FlowConfig
    max_width, max_height : int
        Elaboration maxima; ``max_width`` must be at least :attr:`min_width`.
    clamped : bool
        Output the per-pixel ``clamped`` flag too (default False).
    confidence : bool
        Output the per-pixel ``confidence`` code too (default False).

    Members
    -------
    i : In(pixel_signature(tensor_layout(config)))
    o : Out(pixel_signature(raw_flow_layout(config, clamped, confidence)))
    height : In(range(max_height + 1))
        Run-time frame height (the last row feeds nothing back).
    width : In(range(max_width + 1))
        Run-time frame width (not used: the row feedback checks the rows'
        own lengths, see :attr:`error`).
    error : Out(1)
        Sticky: a row narrower than :attr:`min_width`, longer than
        ``max_width``, or of another length than the row above (the row
        feedback would pair the wrong pixels).
    """

    def __init__(self, config, max_width, max_height, clamped=False, confidence=False):
        self.config = config
        self.max_width, self.max_height = max_width, max_height
        self.clamped = bool(clamped)
        self.confidence = bool(confidence)
        iv = config.intervals
        self._bits = {k: iv[k].bits for k in ("rss", "a", "det", "numerator", "neighbour")}
        self.loop_latency = loop_latency(config)
        self.min_width = min_width(config)
        if max_width < self.min_width:
            raise ValueError(f"max_width must be at least {self.min_width} (the row "
                             f"feedback loop's latency), not {max_width}")
        super().__init__({
            "i": In(pixel_signature(tensor_layout(config))),
            "o": Out(pixel_signature(raw_flow_layout(config, self.clamped,
                                                     self.confidence))),
            "width": In(range(max_width + 1)),
            "height": In(range(max_height + 1)),
            "error": Out(1),
        })

    @property
    def latency(self) -> int:
        return 1 + 2 + self.loop_latency + 1

    def elaborate(self, platform):
        m = Module()
        cfg = self.config
        f, fn = cfg.flow_frac_bits, cfg.neighbour_frac_bits
        flow_bits = cfg.intervals["flow"].bits

        m.submodules.skid = skid = SkidBuffer(self.i.payload.shape())
        wiring.connect(m, wiring.flipped(self.i), skid.i)
        ce = Signal()
        m.d.comb += [ce.eq(~self.o.valid | self.o.ready), skid.o.ready.eq(ce)]

        def reg(value, name, shape=None):
            s = Signal(shape if shape is not None else value.shape(), name=name)
            with m.If(ce):
                m.d.sync += s.eq(value)
            return s

        def group(fields, name):
            """Register ``fields`` (name -> value) as one stage of side data: packed into
            as few registers of at most 64 bits as whole fields allow.  Returns the
            registered fields, each with its own shape.  The same bits as one register
            per field, for a fraction of a cycle simulator's work (one copy per register)."""
            fields = {k: Value.cast(v) for k, v in fields.items()}
            out, chunk, width = {}, [], 0

            def flush():
                if not chunk:
                    return
                r = reg(Cat(*(fields[k] for k in chunk)), f"{name}_{len(out)}" if out else name)
                off = 0
                for k in chunk:
                    w = len(fields[k])
                    out[k] = r[off:off + w].as_signed() if fields[k].shape().signed \
                        else r[off:off + w]
                    off += w
                chunk.clear()

            for k, v in fields.items():
                if chunk and width + len(v) > 64:
                    flush()
                    width = 0
                chunk.append(k)
                width += len(v)
            flush()
            return out

        def group_list(values, name, live=None):
            """:func:`group` of a list (or index -> value dict) of values, only the
            indices in ``live`` (all by default); returns index -> value."""
            items = values.items() if isinstance(values, dict) else enumerate(values)
            return group({j: v for j, v in items if live is None or j in live}, name)

        # -- entry: row position --------------------------------------------
        p = skid.o.payload
        take = skid.o.valid & ce
        next_row = Signal(range(self.max_height + 1))
        row = Mux(p.sof, 0, next_row)
        # The height is sampled with the start of frame: the source may change
        # it for its next frame while this one is still in the skid buffer.
        frame_h = Signal.like(self.height)
        height = Mux(p.sof, self.height, frame_h)
        # Column: the address of the pixel's thetaN in the row buffer.  A row longer
        # than max_width, shorter than min_width, or of another length than the row
        # above raises the error flag (the feedback would pair the wrong pixels).
        next_col = Signal(range(self.max_width))
        col = Mux(p.sof, 0, next_col)
        row_len = Signal(range(self.max_width + 1))
        length = col + 1
        with m.If(take):
            m.d.sync += next_row.eq(Mux(p.eol, row + 1, row))
            m.d.sync += next_col.eq(Mux(p.eol, 0, col + 1))
            with m.If(p.sof):
                m.d.sync += frame_h.eq(self.height)
            with m.If(p.eol):
                m.d.sync += row_len.eq(length)
            with m.If((~p.eol & (col == self.max_width - 1)) |
                      (p.eol & ((length < self.min_width) | ((row != 0) & (length != row_len))))):
                m.d.sync += self.error.eq(1)
        v0 = reg(skid.o.valid, "v0")
        t0 = [reg(p.data[j], f"t{j + 1}_0") for j in range(6)]
        col0 = reg(col, "col0")
        flags0 = group({"first": row == 0, "last": row == height - 1,
                        "sof": p.sof, "eol": p.eol}, "flags0")

        # -- P1: products that need no feedback -------------------------------
        T1, T2, T3, T4, T5, T6 = t0
        v1 = reg(v0, "v1")
        t1 = group_list(t0, "t_1")
        t1t2 = reg(T1 * T2, "t1t2")
        t4sq = reg(T4 * T4, "t4sq_1")
        t6t4 = reg(T6 * T4, "t6t4_1")
        t5t4 = reg(T5 * T4, "t5t4_1")
        flags1 = group(flags0, "flags1")

        # -- P2: the tensor's determinant (its gate is compared in L1) -----------
        v2 = reg(v1, "v2")
        t2 = group_list(t1, "t_2")
        if cfg.ridge:
            det_t2 = reg(t1t2 - t4sq, "det_t2")
            gate2 = det_t2 < cfg.det_threshold_int
        else:
            gate2 = Const(0)
        side = group({"t4sq": t4sq, "t6t4": t6t4, "t5t4": t5t4}, "side_2")
        flags2 = group(flags1, "flags2")
        first2, last2, sof2, eol2 = (flags2[k] for k in ("first", "last", "sof", "eol"))

        # -- loop entry: thetaN from the row buffer -------------------------------
        # Read at the pixel's column in stage 0, registered twice (read_latency=2: the
        # block RAM's output goes straight into a register), so the word is here in
        # stage 2.  The raw flow of (y, x) is written at column x when it leaves the
        # loop, loop_latency + 2 steps after (y, x) was in stage 0, and (y + 1, x)
        # reaches stage 0 at least width >= min_width steps after (y, x): its read
        # comes on a later clock than the write, so it returns the new word, and no
        # read whose word is used meets a write to its address (collision_free).
        m.submodules.rows = rows = LineBuffer(2 * flow_bits, self.max_width,
                                              separate_w_addr=True, read_latency=2,
                                              collision_free=True)
        m.d.comb += [rows.en.eq(ce), rows.addr.eq(col0)]
        above_u = Mux(first2, 0, rows.r_data[:flow_bits].as_signed())
        above_v = Mux(first2, 0, rows.r_data[flow_bits:].as_signed())
        un_e = Mux(first2, cfg.neighbour_preset[0] << fn, above_u >> (f - fn))
        vn_e = Mux(first2, cfg.neighbour_preset[1] << fn, above_v >> (f - fn))
        nb = signed(self._bits["neighbour"])

        # L1
        au = Signal(signed(flow_bits), name="above_u")
        av = Signal(signed(flow_bits), name="above_v")
        m.d.comb += [au.eq(above_u), av.eq(above_v)]
        stage = group({"v": v2, "last": last2, "sof": sof2, "eol": eol2, "gate": gate2,
                       "au": au, "av": av, **side}, "st_l1")
        T = group_list(t2, "t_l1")
        un = reg(un_e, "un", nb)
        vn = reg(vn_e, "vn", nb)

        def carry(st, n, drop=()):
            return group({k: v for k, v in st.items() if k not in drop}, f"st_l{n}")

        # L2: neighbour products
        st2 = carry(stage, 2)
        T_2 = group_list(T, "t_l2")
        p5 = reg(T[4] * un, "t5un")
        p6 = reg(T[5] * vn, "t6vn")
        uu = reg(un * un, "unun")
        vv = reg(vn * vn, "vnvn")
        uv = reg(un * vn, "unvn")
        # L3: second products and the neighbour products' sum
        st3 = carry(st2, 3)
        T_3 = group_list(T_2, "t_l3", live=(0, 1, 2, 4, 5))
        q1 = reg(T_2[0] * uu, "t1uu")
        q2 = reg(T_2[1] * vv, "t2vv")
        q4 = reg(T_2[3] * uv, "t4uv")
        p56 = reg(p5 + p6, "t5un_t6vn")
        # L4: RSS, one addition in series a clock (two carry chains in series, or a
        # carry-save tree and a carry chain, were the slowest paths of the loop on ECP5)
        st4a = carry(st3, "4a")
        T_4a = group_list(T_3, "t_l4a", live=(0, 1, 4, 5))
        s1 = reg((T_3[2] << (2 * fn)) + (p56 << (fn + 1)), "rss_lin")
        rss_b = reg(q2 + (q4 << 1), "rss_b")
        q1_4a = reg(q1, "t1uu_4a")
        st4b = carry(st4a, "4b")
        T_4b = group_list(T_4a, "t_l4b", live=(0, 1, 4, 5))
        rss_a = reg(s1 + q1_4a, "rss_a")
        rss_b_4b = reg(rss_b, "rss_b_4b")
        st4 = carry(st4b, 4, drop=() if cfg.ridge else ("gate",))
        T_4 = group_list(T_4b, "t_l4", live=(0, 1, 4, 5))
        rss = reg(rss_a + rss_b_4b, "rss", signed(self._bits["rss"]))
        # L5, L5b: K (two clocks: the constant multiply's adders, then the clamp)
        st5 = carry(st4, 5, drop=("gate",))
        T_5 = group_list(T_4, "t_l5", live=(0, 1, 4, 5))
        st5b = carry(st5, "5b")
        T_5b = group_list(T_5, "t_l5b", live=(0, 1, 4, 5))
        kb = unsigned(max(cfg.k_max.bit_length(), 1))
        if cfg.ridge:
            k = reg(ridge_k(rss, cfg, stage=lambda fields: group(fields, "k_5"),
                            gate=st4["gate"]), "k", kb)
        else:
            k = Const(0, 1)
        # L6: A1, A2
        st5, T_5 = st5b, T_5b
        st6 = carry(st5, 6)
        T_6 = group_list(T_5, "t_l6", live=(4, 5))
        ab = signed(self._bits["a"])
        a1 = reg(T_5[0] + k, "a1", ab)
        a2 = reg(T_5[1] + k, "a2", ab)
        # L7: products with A
        st7 = carry(st6, 7)
        a1a2 = reg(a1 * a2, "a1a2")
        t5a2 = reg(T_6[4] * a2, "t5a2")
        t6a1 = reg(T_6[5] * a1, "t6a1")
        if self.confidence:
            trace7 = reg(a1 + a2, "trace")
        # L8 (divider input): determinant and numerators
        st8 = carry(st7, 8, drop=("t4sq", "t6t4", "t5t4"))
        det = reg(a1a2 - st7["t4sq"], "det", signed(self._bits["det"]))
        nu = reg(st7["t6t4"] - t5a2, "nu", signed(self._bits["numerator"]))
        nv = reg(st7["t5t4"] - t6a1, "nv", signed(self._bits["numerator"]))
        if self.confidence:
            trace8 = reg(trace7, "trace_8")

        m.submodules.div_u = div_u = FlowDivider(self._bits["numerator"], self._bits["det"],
                                                 f, cfg.quotient_bits, cfg.flow_min,
                                                 cfg.flow_max)
        m.submodules.div_v = div_v = FlowDivider(self._bits["numerator"], self._bits["det"],
                                                 f, cfg.quotient_bits, cfg.flow_min,
                                                 cfg.flow_max)
        m.d.comb += [div_u.ce.eq(ce), div_u.n.eq(nu), div_u.d.eq(det),
                     div_v.ce.eq(ce), div_v.n.eq(nv), div_v.d.eq(det)]
        keep = {"v": st8["v"], "last": st8["last"], "sof": st8["sof"], "eol": st8["eol"],
                "au": st8["au"], "av": st8["av"], "ok": det > 0}
        if self.confidence:
            # Both are positive where det > 0 (A1, A2 >= 0): their bits below the sign.
            keep.update(ldet=bit_length(det[:-1]), ltrace=bit_length(trace8[:-1]))
        for n in range(div_u.latency):
            if self.confidence and n == 1:
                diff = keep.pop("ldet") - keep.pop("ltrace") + CONFIDENCE_OFFSET
                top = (1 << CONFIDENCE_BITS) - 1
                keep["conf"] = Mux(diff < 1, 1, Mux(diff > top, top, diff))[:CONFIDENCE_BITS]
            keep = group(keep, f"keep_d{n}")

        # exit: raw flow, written into the row buffer, output register.
        raw_u = Mux(keep["ok"], div_u.q, keep["au"])
        raw_v = Mux(keep["ok"], div_v.q, keep["av"])
        # The write column: a second column counter, over the pixels leaving the loop.
        next_wcol = Signal(range(self.max_width))
        wcol = Mux(keep["sof"], 0, next_wcol)
        with m.If(ce & keep["v"]):
            m.d.sync += next_wcol.eq(Mux(keep["eol"], 0, wcol + 1))
        m.d.comb += [rows.w_en.eq(keep["v"] & ~keep["last"]),
                     rows.w_addr.eq(wcol),
                     rows.w_data.eq(Cat(raw_u[:flow_bits], raw_v[:flow_bits]))]
        with m.If(ce):
            m.d.sync += [
                self.o.valid.eq(keep["v"]),
                self.o.payload.data.u.eq(raw_u),
                self.o.payload.data.v.eq(raw_v),
                self.o.payload.data.valid.eq(keep["ok"]),
                self.o.payload.sof.eq(keep["sof"]),
                self.o.payload.eol.eq(keep["eol"]),
            ]
            if self.clamped:        # the dividers' flags are 0 where det <= 0
                m.d.sync += self.o.payload.data.clamped.eq(div_u.clamped | div_v.clamped)
            if self.confidence:
                m.d.sync += self.o.payload.data.confidence.eq(Mux(keep["ok"], keep["conf"], 0))
        return m

