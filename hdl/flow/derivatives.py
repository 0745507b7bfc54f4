"""Pipeline 1, the derivative module ("DER"): D(t-2) = (gx, gy, gt) per pixel.

Input: the frame store's lockstep stream, ``data[0..4]`` = F(t-4) .. F(t)
(:func:`~ridgeflow.hdl.memory.frame_store.stored_layout` of 8-bit pixels, depth 4).  Output:
the derivative set of the centre frame F(t-2), three signed bytes,
exactly :func:`ridgeflow.golden.flow.stages.derivative_set`:

- gt = sat(round(sum_i d_i F(t-4+i) / 8), +-127) per pixel (no window);
- gy = the same on the column of F(t-2) (5-tap vertical window, rows clamped);
- gx = the same on the row of F(t-2) (5-tap horizontal window, columns clamped).

Structure: PixelMap (gt, centre pixel) -> VerticalWindow(5) on {pixel, gt}
-> PixelMap (gy) -> HorizontalWindow(5) on {pixel, gy, gt} -> PixelMap (gx).
The derivative taps come from the configuration (any odd mask up to 15).

Each of the three PixelMaps is pipelined in three stages (the mask's sum, its
rounding, its clamp: :func:`derivative_sum`, :func:`derivative_clamp`), so no
path has more than one or two carry chains (what routed timing at 200 MHz on
ECP5 needs).

Latency: ``r`` rows + about ``2 r + 19`` clocks (r = 2: 2 rows + 23 clocks,
``ridgeflow sim --stage der``); the vertical window
flushes its last ``r`` rows after each frame, in the vertical blanking.
Throughput: one pixel per clock.  Memory: ``len(taps) - 1`` line buffers of
16 bits (pixel and gt).
"""

from amaranth.hdl import Module, Mux, signed, unsigned
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.arith.fixed import const_dot, round_shift
from ridgeflow.hdl.memory.frame_store import stored_layout
from ridgeflow.hdl.stream.pixel import pixel_signature
from ridgeflow.hdl.stream.pixel_map import PixelMap
from ridgeflow.hdl.stream.window import HorizontalWindow, VerticalWindow

__all__ = ["Derivatives", "derivative_layout"]


def derivative_layout():
    """(gx, gy, gt), signed bytes."""
    return data.StructLayout({"gx": signed(8), "gy": signed(8), "gt": signed(8)})


def clamp(value, limit):
    """Saturate to the symmetric range [-limit, limit]."""
    return Mux(value > limit, limit, Mux(value < -limit, -limit, value))


def derivative(values, cfg):
    """The derivative mask on ``values`` (shifts and adds, no multiplier), rounded and
    clamped to +-derivative_limit.  Combinational."""
    return derivative_clamp(derivative_sum(values, cfg), cfg)


def derivative_sum(values, cfg):
    """The derivative mask's exact sum (shifts and adds).  Combinational."""
    return const_dot(values, cfg.derivative_taps)


def derivative_clamp(acc, cfg):
    """The mask's sum rounded by ``2**derivative_shift`` and clamped.  Combinational."""
    return clamp(round_shift(acc, cfg.derivative_shift), cfg.derivative_limit)


def _staged(key, compute, cfg, keep):
    """Three pipeline stages of a :class:`PixelMap` that computes one derivative
    ``key`` from the values ``compute(data)`` and passes ``keep(data)`` along: the
    mask's sum, its rounding, its clamp (one carry chain or two per stage)."""
    return [lambda d, *pos: {**keep(d), "acc": derivative_sum(compute(d), cfg)},
            lambda r: {**{k: v for k, v in r.items() if k != "acc"},
                       "rnd": round_shift(r["acc"], cfg.derivative_shift)},
            lambda r: {**{k: v for k, v in r.items() if k != "rnd"},
                       key: clamp(r["rnd"], cfg.derivative_limit)}]


class Derivatives(wiring.Component):
    """The derivative pipeline of one configuration.

    Parameters
    ----------
    config : ridgeflow.golden.flow.config.FlowConfig
    max_width, max_height : int

    Members
    -------
    i : In(pixel_signature(stored_layout(unsigned(8), taps - 1)))
        F(t-4) .. F(t) in lockstep, oldest first.
    o : Out(pixel_signature(derivative_layout()))
    width, height : In(range(max + 1))
    """

    def __init__(self, config, max_width, max_height):
        self.config = config
        self.max_width, self.max_height = max_width, max_height
        self.taps = len(config.derivative_taps)
        super().__init__({
            "i": In(pixel_signature(stored_layout(unsigned(8), self.taps - 1))),
            "o": Out(pixel_signature(derivative_layout())),
            "width": In(range(max_width + 1)),
            "height": In(range(max_height + 1)),
        })

    def elaborate(self, platform):
        m = Module()
        cfg, K = self.config, self.taps
        c = K // 2
        pg = data.StructLayout({"pix": unsigned(8), "gt": signed(8)})
        pgg = data.StructLayout({"pix": unsigned(8), "gy": signed(8), "gt": signed(8)})

        m.submodules.gt = gt = PixelMap(
            stored_layout(unsigned(8), K - 1), pg,
            _staged("gt", lambda d: [d[k] for k in range(K)], cfg, lambda d: {"pix": d[c]}))
        m.submodules.vwin = vwin = VerticalWindow(pg, K, self.max_width, self.max_height)
        m.submodules.gy = gy = PixelMap(
            data.ArrayLayout(pg, K), pgg,
            _staged("gy", lambda w: [w[k].pix for k in range(K)], cfg,
                    lambda w: {"pix": w[c].pix, "gt": w[c].gt}))
        m.submodules.hwin = hwin = HorizontalWindow(pgg, K, self.max_width)
        m.submodules.gx = gx = PixelMap(
            data.ArrayLayout(pgg, K), derivative_layout(),
            _staged("gx", lambda w: [w[k].pix for k in range(K)], cfg,
                    lambda w: {"gy": w[c].gy, "gt": w[c].gt}))
        wiring.connect(m, wiring.flipped(self.i), gt.i)
        wiring.connect(m, gt.o, vwin.i)
        wiring.connect(m, vwin.o, gy.i)
        wiring.connect(m, gy.o, hwin.i)
        wiring.connect(m, hwin.o, gx.i)
        wiring.connect(m, gx.o, wiring.flipped(self.o))
        m.d.comb += [vwin.width.eq(self.width), vwin.height.eq(self.height)]
        return m
