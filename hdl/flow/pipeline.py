"""Pipeline 2, the flow module ("OFC"): derivative sets in, smoothed flow out.

Input: the derivative sets of ``derivative_sets`` consecutive frames in
lockstep, oldest first (for ``paper``: D(t-4), D(t-3), D(t-2) from the
derivative store), or a single set straight from DER when the configuration
needs one (``lownoise``: 11-bit derivatives, temporal mask (1,), so that step 1
is the identity), each in :func:`~ridgeflow.hdl.flow.derivatives.derivative_layout`
of the configuration.  Output:
per pixel the smoothed flow (u, v) in s4.``output_frac_bits`` and its valid
flag, exactly :meth:`ridgeflow.golden.flow.model.FlowModel.flow_from_derivatives`:

1. temporal smoothing (PixelMap): ``sum(taps * D)``, saturated;
2. spatial smoothing: FIR1D x then y (three channels, one window each);
3. tensor products (PixelMap, registered operands and products: six
   multipliers), then rounding and saturation (PixelMap);
4. tensor smoothing: FIR1D x then y (six channels);
5. :class:`~ridgeflow.hdl.flow.ridge.RidgeFlow` (ridge estimator, divisions, row feedback);
6. velocity smoothing: FIR1D x (exact sums) then y (one rounding), the raw
   flow's valid and clamped flags and its confidence code carried with the
   centre tap, then the output valid flag (PixelMap: interior of the frame,
   ``config.border`` pixels, and the raw flow's own flag), the confidence
   cleared where it is 0.

The output's ``clamped`` flag is the range guard: the ridge stage's clamp to
[flow_min, flow_max] limited the pixel's raw u or v
(:func:`ridgeflow.golden.flow.ridge.clamp_hit`, every pixel of the frame,
border included; :attr:`ridgeflow.golden.flow.model.FlowStages.clamped`).  It
costs one bit more in the velocity passes' windows, delay registers and line
buffers (``len(velocity_taps) - 1`` rows of one bit in the y pass).

The output's ``confidence`` (4 bits, 1..15 where valid, 0 elsewhere) is
:attr:`ridgeflow.golden.flow.model.FlowStages.confidence`, a log2 code of the
smallest eigenvalue of the tensor the ridge stage inverts; the same path as
``clamped``, four bits wide.

Latency: 6 rows plus 91 clocks for ``paper``, 13 rows plus 100 clocks for
``improved`` (first input to first output, as ``ridgeflow sim --stage ofc --json``
reports it in ``latency_clocks``).  Throughput: one pixel per clock; each
vertical pass flushes its last rows in the vertical blanking after the frame
(8 rows in all: keep at least 10 lines of blanking).  Minimum frame width:
:attr:`min_width` (the ridge loop).  Multipliers: six tensor products
(registered operands and products) and the ridge estimator's (see
:mod:`ridgeflow.hdl.flow.ridge`); every multiply by a mask tap (temporal, spatial, tensor and
velocity masks) is built from shifts and adds (:func:`~ridgeflow.hdl.arith.fixed.const_dot`),
no DSP block.
"""

from amaranth.hdl import Cat, Module, Mux, signed
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.golden.flow.ridge import CONFIDENCE_BITS
from ridgeflow.golden.flow.stages import TENSOR_PAIRS

from ridgeflow.hdl.stream.chain import connect_chain
from ridgeflow.hdl.flow.derivatives import derivative_layout
from ridgeflow.hdl.stream.fir import FIR1D
from ridgeflow.hdl.arith.fixed import const_dot, round_shift, saturate
from ridgeflow.hdl.memory.frame_store import stored_layout
from ridgeflow.hdl.stream.pixel import pixel_signature
from ridgeflow.hdl.stream.pixel_map import PixelMap
from ridgeflow.hdl.flow.ridge import RidgeFlow, raw_flow_layout, tensor_layout

__all__ = ["FlowPipeline", "flow_layout", "input_layout"]

CHANNELS = ("gx", "gy", "gt")


def flow_layout(cfg):
    """Output pixel: u, v in s4.output_frac_bits (16-bit fields), valid, clamped
    (the pixel's raw flow was limited to [flow_min, flow_max]) and confidence (the
    4-bit code of :attr:`ridgeflow.golden.flow.model.FlowStages.confidence`, 0
    where not valid): bits 15:0, 31:16, 32, 33 and 37:34 of the word."""
    return data.StructLayout({"u": signed(16), "v": signed(16), "valid": 1, "clamped": 1,
                              "confidence": CONFIDENCE_BITS})


def input_layout(cfg):
    """One derivative set of ``cfg`` (:func:`derivative_layout`), or
    ``derivative_sets`` of them in lockstep, oldest first."""
    if cfg.derivative_sets == 1:
        return derivative_layout(cfg)
    return stored_layout(derivative_layout(cfg), cfg.derivative_sets - 1)


class FlowPipeline(wiring.Component):
    """The flow pipeline of one configuration.

    Parameters
    ----------
    config : ridgeflow.golden.flow.config.FlowConfig
    max_width, max_height : int

    Members
    -------
    i : In(pixel_signature(input_layout(config)))
    o : Out(pixel_signature(flow_layout(config)))
    width, height : In(range(max + 1))
    error : Out(1)
        From the ridge loop (frame narrower than :attr:`min_width`).
    """

    def __init__(self, config, max_width, max_height):
        self.config = config
        self.max_width, self.max_height = max_width, max_height
        self._ridge = RidgeFlow(config, max_width, max_height, clamped=True, confidence=True)
        self.min_width = self._ridge.min_width
        super().__init__({
            "i": In(pixel_signature(input_layout(config))),
            "o": Out(pixel_signature(flow_layout(config))),
            "width": In(range(max_width + 1)),
            "height": In(range(max_height + 1)),
            "error": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        cfg, W, H = self.config, self.max_width, self.max_height
        iv = cfg.intervals
        a, b = cfg.temporal_support
        ttaps = cfg.temporal_taps[a:b + 1]

        def temporal_sum(d):
            sets = [d] if cfg.derivative_sets == 1 else [d[k] for k in range(len(ttaps))]
            return [const_dot([s[ch] for s in sets], ttaps) for ch in CHANNELS]

        # Two stages each (sum, then saturation / rounding, then saturation): one or two
        # carry chains per clock.
        blocks = []
        g_shape = data.ArrayLayout(signed(cfg.temporal_bits), 3)
        blocks.append(("temporal", PixelMap(
            input_layout(cfg), g_shape,
            [temporal_sum, lambda r: [saturate(v, cfg.temporal_bits) for v in r]])))
        sx = FIR1D(cfg.spatial_taps, g_shape, cfg.spatial_shift_x, cfg.spatial_bits_x, "x", W, H)
        sy = FIR1D(cfg.spatial_taps, sx.out_shape, cfg.spatial_shift_y, cfg.spatial_bits_y,
                   "y", W, H)
        blocks += [("spatial_x", sx), ("spatial_y", sy)]
        prod_bits = max(iv["product_sq_pre"].bits, iv["product_cross_pre"].bits,
                        (iv["spatial"] * iv["spatial"]).bits)
        p_shape = data.ArrayLayout(signed(prod_bits), 6)
        blocks.append(("products", PixelMap(sy.out_shape, p_shape,
                                            lambda s: [s[i] * s[j] for i, j in TENSOR_PAIRS])))
        q_shape = data.ArrayLayout(signed(cfg.product_bits), 6)
        blocks.append(("product_round", PixelMap(
            p_shape, q_shape,
            [lambda p: [round_shift(p[k], cfg.product_shift) for k in range(6)],
             lambda r: [saturate(v, cfg.product_bits) for v in r]])))
        tx = FIR1D(cfg.tensor_taps, q_shape, cfg.tensor_shift_x, cfg.tensor_bits_x, "x", W, H)
        ty = FIR1D(cfg.tensor_taps, tx.out_shape, cfg.tensor_shift_y, cfg.tensor_bits_y,
                   "y", W, H)
        blocks += [("tensor_x", tx), ("tensor_y", ty)]
        if ty.out_shape != tensor_layout(cfg):
            raise ValueError(f"tensor smoothing gives {ty.out_shape!r}, but the ridge "
                             f"estimator takes {tensor_layout(cfg)!r}")
        blocks.append(("ridge", self._ridge))

        # Velocity smoothing: exact sums in both passes, one rounding; the raw flow's valid
        # and clamped flags travel with the centre tap.  FIR1D's registered adder trees, not
        # one flat sum per channel (a carry-save tree: about 1,000 LUTs per 11-term sum on
        # Virtex-4).
        vt = cfg.velocity_taps
        flags = ("valid", "clamped", "confidence")
        vx = FIR1D(vt, raw_flow_layout(cfg, clamped=True, confidence=True), 0,
                   iv["velocity_x"].bits, "x", W, H, saturate=False, centre=flags)
        vy = FIR1D(vt, vx.out_shape, cfg.output_shift, flow_layout(cfg).members["u"].width,
                   "y", W, H, saturate=False, centre=flags)
        blocks += [("velocity_x", vx), ("velocity_y", vy)]
        B = cfg.border

        def border_tests(p, pos):
            return {"u": p.u, "v": p.v, "valid": p.valid, "clamped": p.clamped,
                    "confidence": p.confidence,
                    "inside": Cat(pos.x >= B, pos.y >= B, pos.x + B < pos.width,
                                  pos.y + B < pos.height)}

        def output(r):
            valid = r["valid"] & r["inside"].all()
            return {"u": r["u"], "v": r["v"], "valid": valid, "clamped": r["clamped"],
                    "confidence": Mux(valid, r["confidence"], 0)}
        blocks.append(("velocity_border", PixelMap(vy.out_shape, flow_layout(cfg),
                                                   [border_tests, output], position=True,
                                                   max_width=W, max_height=H)))

        m.d.comb += self.error.eq(connect_chain(m, self, blocks))
        return m
