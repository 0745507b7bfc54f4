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

Latency: ``r`` rows + about ``2 r + 12`` clocks (r = 2: 2 rows + 16 clocks,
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
    acc = const_dot(values, cfg.derivative_taps)
    return clamp(round_shift(acc, cfg.derivative_shift), cfg.derivative_limit)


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

        def temporal(d):
            return {"pix": d[c], "gt": derivative([d[k] for k in range(K)], cfg)}

        m.submodules.gt = gt = PixelMap(stored_layout(unsigned(8), K - 1), pg, temporal)
        m.submodules.vwin = vwin = VerticalWindow(pg, K, self.max_width, self.max_height)
        m.submodules.gy = gy = PixelMap(
            data.ArrayLayout(pg, K), pgg,
            lambda w: {"pix": w[c].pix, "gt": w[c].gt,
                       "gy": derivative([w[k].pix for k in range(K)], cfg)})
        m.submodules.hwin = hwin = HorizontalWindow(pgg, K, self.max_width)
        m.submodules.gx = gx = PixelMap(
            data.ArrayLayout(pgg, K), derivative_layout(),
            lambda w: {"gx": derivative([w[k].pix for k in range(K)], cfg),
                       "gy": w[c].gy, "gt": w[c].gt})
        wiring.connect(m, wiring.flipped(self.i), gt.i)
        wiring.connect(m, gt.o, vwin.i)
        wiring.connect(m, vwin.o, gy.i)
        wiring.connect(m, gy.o, hwin.i)
        wiring.connect(m, hwin.o, gx.i)
        wiring.connect(m, gx.o, wiring.flipped(self.o))
        m.d.comb += [vwin.width.eq(self.width), vwin.height.eq(self.height)]
        return m
