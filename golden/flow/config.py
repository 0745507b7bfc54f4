"""Named configurations of the flow algorithm, with every fixed-point width.

A :class:`FlowConfig` fixes the whole arithmetic of both pipelines: masks,
shifts, saturation widths, the ridge estimator and the output format.  The
golden models (:mod:`golden.fixed`, :mod:`golden.reference`) and the hardware
(``hdl/``) are all elaborated from one of these objects.

Named configurations
--------------------
``paper``
    Wei's algorithm 2 (Virtex-4 FX60, 2008): derivative mask [1 -8 0 8 -1]/8,
    temporal smoothing [1 2 1], spatial smoothing [3 3 4 3 3], tensor smoothing
    [5 6 5], ridge estimator with k = RSS(thetaN)/28, velocity smoothing
    [1 1 1 2 1 1 1]/8; 7 input frames per output.
``algorithm1``
    The same pipeline with temporal smoothing off (mask [0 4 0], the same gain)
    and the ridge off (plain least squares); 5 input frames per output.
``improved``
    The same two pipelines with other masks and widths, chosen by measurement
    (``ridgeflow sweep``) to beat OpenCV's Farneback's angular error on
    Yosemite with the same 7 input frames and external-store traffic as
    ``paper``.  Scored like the published numbers (yos6..yos12 centred on
    yos9, sky and 8-pixel border excluded, 53,467 pixels): integer model
    2.770 deg (std 3.95, EPE 0.166 px), float reference 2.809 deg (std 4.00,
    EPE 0.171 px), against OpenCV Farneback (pyr_scale 0.5, levels 3, winsize
    15, iterations 3, poly_n 5, poly_sigma 1.2, yos9 -> yos10) 2.859 deg (std
    2.83, EPE 0.139 px) and ``paper`` 6.359 deg: 3 % less angular error than
    Farneback (float 2 %), but a larger spread and end-point error (OpenCV's
    DIS medium: 3.554 deg, EPE 0.165 px).  Translating tree (frame 20,
    20-pixel interior): u = 1.942 +- 0.114 px/frame (median 1.930;
    Farneback's median 1.989), v = 0.001 +- 0.034.  Changes from ``paper``,
    with what each is worth (integer model, the others kept; ``ridgeflow
    sweep``):

    - derivative mask (17 -136 0 136 -17)/2^7, the paper's mask times 17/16
      (gain 1.59 instead of 1.5), still saturated to +-127 (3 signed bytes).
      The odd factor 17 makes exact rounding ties (sum = 64 mod 128) rare:
      round half up then biases each derivative by 1/256 LSB on average
      instead of the paper's 1/16 LSB (ties at 4 mod 8), a bias that the
      smoothing turns into a false gradient in weak texture.  With the
      paper's (1 -8 0 8 -1)/8 instead: 3.092 deg; in ``paper`` itself this
      mask alone gives 6.20 deg (float 5.95).  9-bit derivatives (twice the
      gain, limit 255) give 2.793 deg: no reason to widen the derivative set.
    - temporal mask [1 1 1] (3 derivative sets, 7 input frames, as
      ``paper``), exact in 10 bits (3 x 127 = 381); with the paper's [1 2 1]:
      2.866 deg, with [3 4 3]: 2.797 deg (float 2.759) and 6 constant
      multiplies more.  The 5-set mask [1 2 2 2 1] (9 input frames;
      ``improved_t5`` in the sweep) is more accurate, 2.389 deg (std 3.85, EPE
      0.131 px; float 2.387 deg), but its 4 stored derivative sets make the
      sensor's stores read 22 bytes per pixel instead of 14 (160 instead of
      112 bits of flow-core traffic, 128 instead of 80 bits of storage per
      pixel), which needs 256-bit stores and about 6,700 LUTs more: with it
      the sensor does not fit the FX60 within 50 %.
    - spatial mask [1 2 4 4 4 2 1] (7 taps), x pass unshifted into 14 bits,
      y pass unshifted into 18 bits (exact: these saturators cannot clip);
      with the paper's [3 3 4 3 3]: 3.122 deg.
    - products /2^16 into 18 bits (can clip: one bit of headroom, as in
      ``paper``; none of the bundled sequences reaches it).
    - tensor mask [1 2 2 4 4 4 4 4 2 2 1] (11 taps), x and y passes /2^5 into
      18 bits (exact); a 9-tap mask: 2.889 deg, [5 6 5]: 3.950 deg, 16-bit
      tensors: 2.900 deg.
    - no ridge (``ridge=False``; ``k_max=0`` so that A1, A2 have the proven
      range of T1, T2, 18 bits): with this much smoothing the tensor is
      rarely ill-conditioned; the paper's ridge gives 2.781 deg (float
      2.831), no better, for 9 more multipliers (15 more DSP48, 4 multipliers
      with operands over 18 bits).
    - velocity mask [2 2 2 4 4 4 4 4 2 2 2]/32 (11 taps); the paper's:
      2.912 deg.
    - unchanged: raw flow s4.6 clamped to [-8, 7], output s4.8.

    Every tap of the spatial, temporal, tensor and velocity masks is a power
    of two (shifts, no multiplies): bell-shaped masks of the same sizes
    ([1 3 6 7 6 3 1], [1 2 3 4 5 6 5 4 3 2 1], [1 2 3 4 4 4 4 4 3 2 1]) score
    worse (2.977 deg) and need 98 constant multiplies (shift-and-add logic).

    Hardware (640x480, ``ridgeflow sweep``): 13 variable multipliers, all
    18x18 signed (6 tensor products, 7 in the solution; ``paper``: 22, one
    over 18 bits), 13 DSP48 by the sweep's count (``paper``: 23), plus 12
    constant multiplies in the derivative masks (x17, x136: shifts and adds,
    no DSP48; ``paper``: 66); line buffers 31 rows, 1,726
    bits per column, about 98 BRAM18 (``paper``: 17 rows, 558 bits, about
    33); external stores 4 frames and 2 derivative sets (80 bits per pixel,
    2.9 MiB, as ``paper``), traffic 112 bits per pixel (as ``paper``);
    invalid border 15 pixels; 6 lines of vertical blanking suffice (the
    harness gives 10; 5 are enough, with 4 the source stalls: ``ridgeflow sim
    yosemite --stage flow --backend verilator --config improved --crop 48x32
    --vblank N``); the output lags the input by 15 rows plus 113 clocks
    (``ridgeflow sim --stage flow --config improved --json``, ``latency_clocks``;
    the temporal mask does not change it, [1 2 2 2 1] gives the same).  The hardware of ``hdl/``
    elaborates it unchanged and matches the integer model bit for bit
    (``ridgeflow sim yosemite --stage flow --backend verilator --config
    improved``: 9 flow fields, 0 mismatches, ``pixels_per_clock`` 1.0, also
    under ``--stall 0.3``).

    Synthesised: the whole sensor with ``improved`` on the FX60 is in
    docs/synthesis.md (generated by ``ridgeflow report``).  In the wide passes
    (:mod:`ridgeflow.hdl.stream.window`, :mod:`ridgeflow.hdl.arith.adder_tree`) edge
    replication costs ``r + 1`` 2:1 multiplexers per bit in a vertical window
    and ``3 r - 1`` in a horizontal one, and every adder is a carry chain in a
    registered tree.
    Zero padding at the tensor smoothing instead, which AND gates
    would implement at about the same cost, scored 2.387 deg (integer
    model, with the 5-set mask, against 2.389 deg with edge replication): no
    reason to leave edge replication, the rule of every other pass.
``lownoise``
    ``improved`` with its temporal smoothing moved from OFC's derivative
    sets to DER's raw frames: DER smooths the frames around the centre one by
    [1 2 2 2 1] (``frame_smoothing_taps``; the smoothed frame is exact, 11
    bits unsigned), takes gx and gy of the smoothed frame with ``improved``'s
    mask (17 -136 0 136 -17)/2^7 and gt with that mask convolved with the
    smoothing, (17 -102 -238 -102 0 102 238 102 -17)/2^7 over 9 raw frames,
    and saturates each to +-1016 (11 bits, the range of ``improved_t5``'s
    5-set temporal sum).  OFC takes that one derivative set straight from
    DER (``temporal_taps`` (1,)): no derivative set is stored.  By linearity
    this is ``improved_t5``'s [1 2 2 2 1] over derivative sets, with one
    rounding of the derivatives instead of one per set; after the derivative
    it is ``improved_t5`` (x pass /4 into 14 bits, products /2^15).  Yosemite
    (9 frames, yos5..yos13 centred on yos9): integer model 2.368 deg (std
    3.87, EPE 0.129 px), float reference 2.367 deg (``improved_t5``: 2.389);
    at the frame stores' memory port 9 bytes per pixel (8 stored raw frames
    read, the current one written; ``improved`` 17, ``improved_t5`` 25:
    :mod:`ridgeflow.golden.flow.memory_traffic`).  With the frame smoothing
    [1 2 1] (7 frames, 7 bytes per pixel): 2.880 deg; the binomial
    [1 4 6 4 1]: 2.533 deg; 10-bit derivatives: 2.380 deg, bytes: 2.423 deg
    (``ridgeflow sweep``).  ``hdl/`` builds its stage tops: DER with the
    frame smoothing and the 9-tap gt by shifts and adds and 11-bit
    derivatives, and OFC fed that one set directly (its temporal stage the
    identity); ``ridgeflow sim yosemite --stage flow --config lownoise
    --backend verilator --crop 48x40 --frames 0:11``: 3 flow fields, 0
    mismatches, 1.0 pixels per clock (also under ``--stall 0.3``), latency
    842 clocks (``improved``: 845).  Not yet its sensor (raw frame stores 8
    deep, no derivative store); every command that would elaborate the sensor
    refuses it (:func:`ridgeflow.sim.toolchain.designs.require_hardware`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

from ridgeflow.golden.fixedpoint import Interval, signed_range

__all__ = ["FlowConfig", "CONFIGS", "get_config", "config_names"]


def _radius(taps) -> int:
    return (len(taps) - 1) // 2


@dataclass(frozen=True)
class FlowConfig:
    """The arithmetic of the two flow pipelines.

    Fixed-point formats (``sN.F`` = N-bit two's complement, F fractional bits)
    ------------------------------------------------------------------------
    - pixels: unsigned 8 bit.
    - smoothed frame (DER): ``S = sum(frame_smoothing_taps * frames)`` over
      the frames around the centre one, exact (``(1,)``: the centre frame).
    - derivatives gx, gy, gt: gx, gy ``sum(derivative_taps * S)`` across
      the columns and rows of ``S``; gt ``sum(gt_taps * frames)`` across the
      frames, ``gt_taps`` the convolution of ``derivative_taps`` with
      ``frame_smoothing_taps`` (the temporal derivative of ``S``); each
      rounded by ``derivative_shift``, saturated to +-``derivative_limit``
      (symmetric).
    - temporal sum: ``sum(temporal_taps * D)``, saturated to ``temporal_bits``.
    - spatial smoothing: x pass then y pass, each rounded by its shift and
      saturated to ``spatial_bits`` (only where a clip is possible).
    - tensor products: rounded by ``product_shift``, saturated to
      ``product_bits``.
    - tensor smoothing: x then y pass, rounded, saturated to ``tensor_bits``.
      The results T are read as ``sX.tensor_frac_bits`` real numbers.
    - ridge estimator: see :mod:`golden.fixed` (``det`` and ``K`` in units of
      2^-(2*tensor_frac_bits) and 2^-tensor_frac_bits).
    - raw flow: ``s4.flow_frac_bits`` clamped to [``flow_min``, ``flow_max``].
    - output flow: ``s.output_frac_bits`` after velocity smoothing.
    """

    name: str
    derivative_taps: tuple = (1, -8, 0, 8, -1)
    derivative_shift: int = 3
    derivative_limit: int = 127
    frame_smoothing_taps: tuple = (1,)
    temporal_taps: tuple = (1, 2, 1)
    temporal_bits: int = 9
    spatial_taps: tuple = (3, 3, 4, 3, 3)
    spatial_shift_x: int = 2
    spatial_bits_x: int = 11
    spatial_shift_y: int = 2
    spatial_bits_y: int = 14
    product_shift: int = 10
    product_bits: int = 14
    tensor_taps: tuple = (5, 6, 5)
    tensor_shift_x: int = 3
    tensor_bits_x: int = 15
    tensor_shift_y: int = 3
    tensor_bits_y: int = 16
    tensor_frac_bits: int = 3
    ridge: bool = True
    det_threshold: float = 0.5
    k_divisor: int = 28
    neighbour_frac_bits: int = 4
    neighbour_preset: tuple = (1, 1)
    k_max: int = (1 << 16) - 1
    flow_frac_bits: int = 6
    flow_min: int = -8
    flow_max: int = 7
    velocity_taps: tuple = (1, 1, 1, 2, 1, 1, 1)
    velocity_shift: int = 3
    output_frac_bits: int = 8

    def __post_init__(self):
        for field in ("frame_smoothing_taps", "derivative_taps", "temporal_taps",
                      "spatial_taps", "tensor_taps", "velocity_taps"):
            taps = getattr(self, field)
            if len(taps) % 2 != 1:
                raise ValueError(f"{field} must have an odd number of taps, not {len(taps)}")
            if not all(isinstance(t, int) for t in taps):
                raise ValueError(f"{field} must be integers, not {taps!r}")
        if sum(self.velocity_taps) != 1 << self.velocity_shift:
            raise ValueError(f"velocity_taps must sum to 2**velocity_shift = "
                             f"{1 << self.velocity_shift}, not {sum(self.velocity_taps)}")
        if not any(self.temporal_taps):
            raise ValueError("temporal_taps must not be all zero")
        if not (self.frame_smoothing_taps[0] and self.frame_smoothing_taps[-1]):
            raise ValueError(f"frame_smoothing_taps must not start or end with 0, not "
                             f"{self.frame_smoothing_taps!r}")
        if self.neighbour_frac_bits > self.flow_frac_bits:
            raise ValueError("neighbour_frac_bits must not exceed flow_frac_bits")
        if self.output_frac_bits > self.flow_frac_bits + 2 * self.velocity_shift:
            raise ValueError("output_frac_bits exceeds the exact velocity sum's precision")
        if self.flow_min >= 0 or self.flow_max <= 0:
            raise ValueError("flow clamp range must contain 0")
        # Fail at construction, not in the middle of a frame, if a width is wrong.
        self.intervals  # noqa: B018

    # -- frame windows ---------------------------------------------------
    @property
    def temporal_support(self) -> tuple[int, int]:
        """First and last index of the non-zero temporal taps."""
        nz = [i for i, t in enumerate(self.temporal_taps) if t]
        return nz[0], nz[-1]

    @property
    def derivative_window(self) -> int:
        """Raw frames DER reads per derivative set (the centre frame's set)."""
        return len(self.derivative_taps) + len(self.frame_smoothing_taps) - 1

    @property
    def gt_taps(self) -> tuple:
        """The temporal derivative's mask over the ``derivative_window`` raw frames:
        ``derivative_taps`` convolved with ``frame_smoothing_taps``."""
        d, f = self.derivative_taps, self.frame_smoothing_taps
        return tuple(sum(d[i] * f[j - i] for i in range(len(d)) if 0 <= j - i < len(f))
                     for j in range(self.derivative_window))

    @property
    def derivative_sets(self) -> int:
        """Number of derivative sets the flow pipeline reads per output."""
        a, b = self.temporal_support
        return b - a + 1

    @property
    def frames_needed(self) -> int:
        """Input frames per output flow field (output belongs to the centre one)."""
        return self.derivative_sets + self.derivative_window - 1

    @property
    def border(self) -> int:
        """Width of the frame border whose output is flagged invalid."""
        return (_radius(self.derivative_taps) + _radius(self.spatial_taps)
                + _radius(self.tensor_taps) + _radius(self.velocity_taps))

    # -- ridge constants ------------------------------------------------
    @property
    def det_threshold_int(self) -> int:
        """det < threshold in real units, as an integer bound on T1*T2 - T4^2."""
        return int(round(self.det_threshold * (1 << (2 * self.tensor_frac_bits))))

    @cached_property
    def k_scale(self) -> tuple[int, int]:
        """(mul, shift): K = (RSS * mul) >> shift approximates RSS/(k_divisor*2^(2*fn)).

        ``mul`` is the 7-bit constant (64..127) nearest the exact reciprocal.
        """
        divisor = self.k_divisor * (1 << (2 * self.neighbour_frac_bits))
        shift = 0
        while (1 << shift) / divisor < 64:
            shift += 1
        return int(round((1 << shift) / divisor)), shift

    @property
    def quotient_bits(self) -> int:
        """Bits of the divider's unsigned quotient (flow_frac_bits + 1 fraction bits)."""
        return (max(-self.flow_min, self.flow_max) << (self.flow_frac_bits + 1)).bit_length()

    @property
    def output_shift(self) -> int:
        return self.flow_frac_bits + 2 * self.velocity_shift - self.output_frac_bits

    # -- proven ranges ----------------------------------------------------
    @cached_property
    def intervals(self) -> dict[str, Interval]:
        """Range of every intermediate signal, and which saturators can clip.

        Keys ending in ``_pre`` are before saturation; ``can_clip`` lists the
        saturators whose input range exceeds their width.
        """
        iv: dict[str, Interval] = {}
        pix = Interval(0, 255)
        # gx, gy on the smoothed frame, and gt (the union of their ranges).
        dxy = pix.dot(self.frame_smoothing_taps).dot(self.derivative_taps)
        dt = pix.dot(self.gt_taps)
        d = Interval(min(dxy.lo, dt.lo), max(dxy.hi, dt.hi)).round_shift(self.derivative_shift)
        iv["derivative_pre"] = d
        lim = self.derivative_limit
        iv["derivative"] = Interval(max(d.lo, -lim), min(d.hi, lim))
        t = iv["derivative"].dot(self.temporal_taps)
        iv["temporal_pre"] = t
        iv["temporal"] = t.clamp_bits(self.temporal_bits)
        sx = iv["temporal"].dot(self.spatial_taps).round_shift(self.spatial_shift_x)
        iv["spatial_x_pre"] = sx
        iv["spatial_x"] = sx.clamp_bits(self.spatial_bits_x)
        sy = iv["spatial_x"].dot(self.spatial_taps).round_shift(self.spatial_shift_y)
        iv["spatial_y_pre"] = sy
        iv["spatial"] = sy.clamp_bits(self.spatial_bits_y)
        sq = iv["spatial"].square().round_shift(self.product_shift)
        cross = (iv["spatial"] * iv["spatial"]).round_shift(self.product_shift)
        iv["product_sq_pre"] = sq
        iv["product_cross_pre"] = cross
        psq = Interval(max(sq.lo, 0), min(sq.hi, signed_range(self.product_bits)[1]))
        iv["product_sq"] = psq
        iv["product_cross"] = cross.clamp_bits(self.product_bits)
        for kind in ("sq", "cross"):
            p = iv[f"product_{kind}"]
            tx = p.dot(self.tensor_taps).round_shift(self.tensor_shift_x)
            iv[f"tensor_x_{kind}_pre"] = tx
            tx = tx.clamp_bits(self.tensor_bits_x)
            iv[f"tensor_x_{kind}"] = tx
            ty = tx.dot(self.tensor_taps).round_shift(self.tensor_shift_y)
            iv[f"tensor_{kind}_pre"] = ty
            iv[f"tensor_{kind}"] = ty.clamp_bits(self.tensor_bits_y)
        tsq, tcr = iv["tensor_sq"], iv["tensor_cross"]
        fn = self.neighbour_frac_bits
        un = Interval(self.flow_min << fn, self.flow_max << fn)
        iv["neighbour"] = un
        rss = (tsq.scale(1 << (2 * fn)) + (tcr * un).scale(2 << fn).scale(2)
               + tsq * un.square().scale(2) + (tcr * un * un).scale(2))
        iv["rss"] = rss
        mul, shift = self.k_scale
        kraw = Interval(0, max(rss.hi, 0) * mul >> shift)
        iv["k_pre"] = kraw
        iv["k"] = Interval(0, min(kraw.hi, self.k_max))
        a = tsq + iv["k"]
        iv["a"] = a
        iv["det_tensor"] = tsq * tsq - tcr.square()
        iv["det"] = a * a - tcr.square()
        iv["numerator"] = tcr * tcr - tcr * a
        iv["dividend"] = Interval(0, max(-iv["numerator"].lo, iv["numerator"].hi)
                                  << (self.flow_frac_bits + 1))
        iv["flow"] = Interval(self.flow_min << self.flow_frac_bits,
                              self.flow_max << self.flow_frac_bits)
        vx = iv["flow"].dot(self.velocity_taps)
        iv["velocity_x"] = vx
        vy = vx.dot(self.velocity_taps)
        iv["velocity_y"] = vy
        iv["output"] = vy.round_shift(self.output_shift)
        return iv

    @cached_property
    def can_clip(self) -> dict[str, bool]:
        """Which saturators can clip, proven from :attr:`intervals`."""
        iv = self.intervals
        return {
            "derivative": iv["derivative_pre"] != iv["derivative"],
            "temporal": not iv["temporal_pre"].fits(self.temporal_bits),
            "spatial_x": not iv["spatial_x_pre"].fits(self.spatial_bits_x),
            "spatial_y": not iv["spatial_y_pre"].fits(self.spatial_bits_y),
            "product": not (iv["product_sq_pre"].fits(self.product_bits)
                            and iv["product_cross_pre"].fits(self.product_bits)),
            "tensor_x": not (iv["tensor_x_sq_pre"].fits(self.tensor_bits_x)
                             and iv["tensor_x_cross_pre"].fits(self.tensor_bits_x)),
            "tensor_y": not (iv["tensor_sq_pre"].fits(self.tensor_bits_y)
                             and iv["tensor_cross_pre"].fits(self.tensor_bits_y)),
            "k": iv["k_pre"].hi > self.k_max,
        }

    def with_(self, **changes) -> "FlowConfig":
        """A copy with some fields changed (``name`` should change too)."""
        return replace(self, **changes)


CONFIGS: dict[str, FlowConfig] = {
    "paper": FlowConfig(name="paper"),
    "algorithm1": FlowConfig(name="algorithm1", temporal_taps=(0, 4, 0), ridge=False),
    "improved": FlowConfig(
        name="improved",
        derivative_taps=(17, -136, 0, 136, -17), derivative_shift=7, derivative_limit=127,
        temporal_taps=(1, 1, 1), temporal_bits=10,
        spatial_taps=(1, 2, 4, 4, 4, 2, 1),
        spatial_shift_x=0, spatial_bits_x=14, spatial_shift_y=0, spatial_bits_y=18,
        product_shift=16, product_bits=18,
        tensor_taps=(1, 2, 2, 4, 4, 4, 4, 4, 2, 2, 1),
        tensor_shift_x=5, tensor_bits_x=18, tensor_shift_y=5, tensor_bits_y=18,
        ridge=False, k_max=0,
        velocity_taps=(2, 2, 2, 4, 4, 4, 4, 4, 2, 2, 2), velocity_shift=5,
    ),
    "lownoise": FlowConfig(
        name="lownoise",
        derivative_taps=(17, -136, 0, 136, -17), derivative_shift=7, derivative_limit=1016,
        frame_smoothing_taps=(1, 2, 2, 2, 1),
        temporal_taps=(1,), temporal_bits=11,
        spatial_taps=(1, 2, 4, 4, 4, 2, 1),
        spatial_shift_x=2, spatial_bits_x=14, spatial_shift_y=0, spatial_bits_y=18,
        product_shift=15, product_bits=18,
        tensor_taps=(1, 2, 2, 4, 4, 4, 4, 4, 2, 2, 1),
        tensor_shift_x=5, tensor_bits_x=18, tensor_shift_y=5, tensor_bits_y=18,
        ridge=False, k_max=0,
        velocity_taps=(2, 2, 2, 4, 4, 4, 4, 4, 2, 2, 2), velocity_shift=5,
    ),
}


def config_names() -> list[str]:
    return list(CONFIGS)


def get_config(name: str) -> FlowConfig:
    """The named configuration; ValueError listing the known names otherwise."""
    try:
        return CONFIGS[name]
    except KeyError:
        raise ValueError(f"unknown configuration {name!r} "
                         f"(known: {', '.join(CONFIGS)})") from None
