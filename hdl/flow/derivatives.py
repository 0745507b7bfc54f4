"""Pipeline 1, the derivative module ("DER"): D(c) = (gx, gy, gt) per pixel.

Input: the frame store's lockstep stream of the ``N = derivative_window`` frames
around the centre one c, oldest first (:func:`~ridgeflow.hdl.memory.frame_store.stored_layout`
of 8-bit pixels, depth ``N - 1``; ``paper``: F(t-4) .. F(t), c = t - 2;
``lownoise``: F(t-8) .. F(t), c = t - 4).  Output: the derivative set of the
centre frame in :func:`derivative_layout` of the configuration, exactly
:func:`ridgeflow.golden.flow.stages.derivative_set`:

- S = sum_j s_j F(c - R + j), the frames around the centre smoothed over time by
  ``frame_smoothing_taps`` s (R their radius), exact (:func:`smoothed_shape`;
  with ``(1,)`` S is the centre frame itself, 8 bits);
- gt = sat(round(sum_i t_i F(c - N//2 + i) / 2^shift), +-limit) per pixel (no
  window), t = ``gt_taps`` (the derivative mask convolved with the smoothing);
- gy = the same with ``derivative_taps`` on the column of S (vertical window,
  rows clamped);
- gx = the same on the row of S (horizontal window, columns clamped).

Structure: PixelMap (gt, S) -> VerticalWindow(K) on {S, gt} -> PixelMap (gy)
-> HorizontalWindow(K) on {S, gy, gt} -> PixelMap (gx), K = len(derivative_taps).
Every mask (smoothing, gt, derivative) comes from the configuration and is
built from shifts and adds (:func:`~ridgeflow.hdl.arith.fixed.const_dot`, no
multiplier).

Each of the three PixelMaps is pipelined in three stages (the mask's sum, its
rounding, its clamp: :func:`derivative_sum`, :func:`derivative_clamp`; the
first stage also sums S), so no path has more than one or two carry chains (what
routed timing at 200 MHz on ECP5 needs).

Latency: ``r`` rows + about ``2 r + 19`` clocks, r = K // 2 (r = 2: 2 rows + 23
clocks, ``ridgeflow sim --stage der``), whatever the number of frames; the
vertical window flushes its last ``r`` rows after each frame, in the vertical
blanking.  Throughput: one pixel per clock.  Memory: ``K - 1`` line buffers of
S and gt (16 bits for ``paper``, 22 for ``lownoise``).
"""

from amaranth.hdl import Module, Mux, signed, unsigned
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.golden.fixedpoint import Interval

from ridgeflow.hdl.arith.fixed import const_dot, round_shift
from ridgeflow.hdl.memory.frame_store import stored_layout
from ridgeflow.hdl.stream.pixel import pixel_signature
from ridgeflow.hdl.stream.pixel_map import PixelMap
from ridgeflow.hdl.stream.window import HorizontalWindow, VerticalWindow

__all__ = ["Derivatives", "derivative_layout", "derivative_bits", "smoothed_shape"]


def derivative_bits(cfg=None) -> int:
    """Bits of each signed derivative: a byte, or those of the configuration's
    derivative range when it needs more (``derivative_limit`` over 127: 11 bits for
    ``lownoise``'s +-1016); 8 without a configuration."""
    return 8 if cfg is None else max(8, cfg.intervals["derivative"].bits)


def derivative_layout(cfg=None):
    """(gx, gy, gt), each signed :func:`derivative_bits` (signed bytes without a
    configuration, and for every configuration with ``derivative_limit <= 127``)."""
    b = derivative_bits(cfg)
    return data.StructLayout({"gx": signed(b), "gy": signed(b), "gt": signed(b)})


def smoothed_shape(cfg):
    """The exact shape of the smoothed frame S = sum(frame_smoothing_taps * frames) of
    8-bit pixels: unsigned(8) for ``(1,)``, unsigned(11) for ``(1, 2, 2, 2, 1)``."""
    iv = Interval(0, 255).dot(cfg.frame_smoothing_taps)
    return unsigned(iv.hi.bit_length()) if iv.lo >= 0 else signed(iv.bits)


def clamp(value, limit):
    """Saturate to the symmetric range [-limit, limit]."""
    return Mux(value > limit, limit, Mux(value < -limit, -limit, value))


def derivative(values, cfg, taps=None):
    """The derivative mask (``taps``, default ``derivative_taps``) on ``values``
    (shifts and adds, no multiplier), rounded and clamped to +-derivative_limit.
    Combinational."""
    return derivative_clamp(derivative_sum(values, cfg, taps), cfg)


def derivative_sum(values, cfg, taps=None):
    """The exact sum of ``taps`` (default ``derivative_taps``; ``gt_taps`` for gt)
    times ``values`` (shifts and adds).  Combinational."""
    return const_dot(values, cfg.derivative_taps if taps is None else taps)


def derivative_clamp(acc, cfg):
    """The mask's sum rounded by ``2**derivative_shift`` and clamped.  Combinational."""
    return clamp(round_shift(acc, cfg.derivative_shift), cfg.derivative_limit)


def _staged(key, compute, cfg, keep, taps=None):
    """Three pipeline stages of a :class:`PixelMap` that computes one derivative
    ``key`` from the values ``compute(data)`` with the mask ``taps`` (default
    ``derivative_taps``) and passes ``keep(data)`` along: the mask's sum, its
    rounding, its clamp (one carry chain or two per stage)."""
    return [lambda d, *pos: {**keep(d), "acc": derivative_sum(compute(d), cfg, taps)},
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
    i : In(pixel_signature(stored_layout(unsigned(8), config.derivative_window - 1)))
        The ``derivative_window`` frames around the centre one in lockstep, oldest
        first (``paper``: F(t-4) .. F(t)).
    o : Out(pixel_signature(derivative_layout(config)))
    width, height : In(range(max + 1))
    """

    def __init__(self, config, max_width, max_height):
        self.config = config
        self.max_width, self.max_height = max_width, max_height
        self.taps = len(config.derivative_taps)
        self.frames = config.derivative_window
        super().__init__({
            "i": In(pixel_signature(stored_layout(unsigned(8), self.frames - 1))),
            "o": Out(pixel_signature(derivative_layout(config))),
            "width": In(range(max_width + 1)),
            "height": In(range(max_height + 1)),
        })

    def elaborate(self, platform):
        m = Module()
        cfg, K, N = self.config, self.taps, self.frames
        c = K // 2
        smooth = tuple(cfg.frame_smoothing_taps)
        d_shape = signed(derivative_bits(cfg))
        s_shape = smoothed_shape(cfg)
        pg = data.StructLayout({"pix": s_shape, "gt": d_shape})
        pgg = data.StructLayout({"pix": s_shape, "gy": d_shape, "gt": d_shape})

        def smoothed(d):
            if smooth == (1,):
                return d[N // 2]
            return const_dot([d[c + j] for j in range(len(smooth))], smooth)

        m.submodules.gt = gt = PixelMap(
            stored_layout(unsigned(8), N - 1), pg,
            _staged("gt", lambda d: [d[k] for k in range(N)], cfg,
                    lambda d: {"pix": smoothed(d)}, cfg.gt_taps))
        m.submodules.vwin = vwin = VerticalWindow(pg, K, self.max_width, self.max_height)
        m.submodules.gy = gy = PixelMap(
            data.ArrayLayout(pg, K), pgg,
            _staged("gy", lambda w: [w[k].pix for k in range(K)], cfg,
                    lambda w: {"pix": w[c].pix, "gt": w[c].gt}))
        m.submodules.hwin = hwin = HorizontalWindow(pgg, K, self.max_width)
        m.submodules.gx = gx = PixelMap(
            data.ArrayLayout(pgg, K), derivative_layout(cfg),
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
