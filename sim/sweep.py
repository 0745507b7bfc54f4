"""Accuracy and hardware cost of candidate configurations, for ``ridgeflow sweep``.

For every configuration of :data:`CANDIDATES` (``paper``, ``algorithm1``,
``improved`` and one-change variants of ``improved`` that show what each of
its choices is worth), prints:

- Yosemite, scored as ``ridgeflow eval yosemite`` scores it (frames centred on
  yos9, sky and an 8-pixel border excluded, 100 % density): ``aae_deg``,
  ``aae_std_deg``, ``epe_px`` of the integer model (``fixed``) and the float
  reference (``float``);
- the bundled translating tree (horizontal motion of about 2 px/frame, no
  ground-truth file): mean, standard deviation and median of u and v over the
  interior (:data:`TREE_MARGIN` pixels from every edge) of the flow of frame
  :data:`TREE_FRAME`;
- the hardware cost (:func:`hardware_cost`): line buffers (rows x bits of each
  vertical pass), stored frames and derivative sets (memory capacity and
  traffic per pixel, with external frame stores, and the bytes per pixel at
  the stores' memory port), multipliers (count, operand
  widths, DSP48 18x18 blocks), the constant multiplies of the mask taps (built
  from shifts and adds, no DSP48) and the vertical blanking the core needs.

Deterministic (no random input); takes well under a minute.
"""

from __future__ import annotations

import math
import time
from dataclasses import fields

import numpy as np

from ridgeflow.golden.flow.config import CONFIGS, FlowConfig
from ridgeflow.golden.flow.memory_traffic import memory_port_bytes
from ridgeflow.golden.fixedpoint import Interval, signed_range
from ridgeflow.golden.io.flo import read_flo
from ridgeflow.golden.flow.metrics import score, yosemite_mask
from ridgeflow.golden.flow.model import FlowModel

from ridgeflow.sim.errors import InputError
from ridgeflow.sim.sequences import BUNDLED, load_frames

#: The translating tree: flow of this frame (0-based index), interior margin.

__all__ = ["TREE_FRAME", "TREE_MARGIN", "FX60", "BRAM_DEPTH", "refit", "CANDIDATES", "yosemite_scores", "tree_stats", "hardware_cost", "sweep"]


#: The translating tree: flow of this frame (0-based index), interior margin.
TREE_FRAME = 20


TREE_MARGIN = 20


#: Virtex-4 FX60 resources the cost is compared with.
FX60 = {"bram18": 232, "dsp48": 128, "luts": 50560}


#: Line buffers are counted as block RAMs 1024 words deep and 18 bits wide.
BRAM_DEPTH, BRAM_WIDTH = 1024, 18


# -- candidates -------------------------------------------------------------------
def refit(cfg: FlowConfig, name: str | None = None, **changes) -> FlowConfig:
    """``cfg`` with ``changes``, and the shifts re-derived for its widths.

    The rule ``improved`` was built with (``refit(improved) == improved``):
    temporal_bits exactly holds the temporal sum; each spatial and tensor pass
    gets the smallest shift with which its proven range fits its width (so
    those saturators can never clip); the product gets the smallest shift
    with which the square's range fits ``product_bits + 1`` (one bit of
    allowed clipping, as in ``paper``).
    """
    cfg = cfg.with_(name=name or cfg.name, **changes)
    lim = cfg.derivative_limit
    t = Interval(-lim, lim).dot(cfg.temporal_taps)

    def shift(iv, taps, bits):
        s = 0
        while not iv.dot(taps).round_shift(s).fits(bits):
            s += 1
        return s

    sx_s = shift(t, cfg.spatial_taps, cfg.spatial_bits_x)
    sx = t.dot(cfg.spatial_taps).round_shift(sx_s)
    sy_s = shift(sx, cfg.spatial_taps, cfg.spatial_bits_y)
    sy = sx.dot(cfg.spatial_taps).round_shift(sy_s)
    p_s = 0
    while not sy.square().round_shift(p_s).fits(cfg.product_bits + 1):
        p_s += 1
    p = Interval(*signed_range(cfg.product_bits))
    tx_s = shift(p, cfg.tensor_taps, cfg.tensor_bits_x)
    tx = p.dot(cfg.tensor_taps).round_shift(tx_s)
    ty_s = shift(tx, cfg.tensor_taps, cfg.tensor_bits_y)
    return cfg.with_(temporal_bits=t.bits, spatial_shift_x=sx_s, spatial_shift_y=sy_s,
                     product_shift=p_s, tensor_shift_x=tx_s, tensor_shift_y=ty_s)


def _candidates() -> list[tuple[str, FlowConfig, str]]:
    imp = CONFIGS["improved"]
    low = CONFIGS["lownoise"]
    return [
        ("paper", CONFIGS["paper"], "Wei's algorithm 2"),
        ("algorithm1", CONFIGS["algorithm1"], "no temporal smoothing, no ridge"),
        ("improved", imp, "the chosen configuration"),
        ("paper_d17", CONFIGS["paper"].with_(
            name="paper_d17", derivative_taps=(17, -136, 0, 136, -17), derivative_shift=7),
         "paper with improved's derivative mask only (17/16 of the gain; rounding ties "
         "1/128 instead of 1/8 of the sums)"),
        ("improved_d8", refit(imp, "improved_d8", derivative_taps=(1, -8, 0, 8, -1),
                              derivative_shift=3),
         "improved with paper's derivative (1 -8 0 8 -1)/8: round-half-up ties bias "
         "every derivative by +1/16 LSB"),
        ("improved_t3", refit(imp, "improved_t3", temporal_taps=(1, 2, 1)),
         "improved with paper's temporal mask (3 derivative sets, 7 frames)"),
        ("improved_t5", refit(imp, "improved_t5", temporal_taps=(1, 2, 2, 2, 1)),
         "improved with a 5-set temporal mask [1 2 2 2 1] (9 frames): more accurate, but "
         "4 stored derivative sets, so the sensor's stores read 22 bytes per pixel and "
         "need 256 bits (about 6,700 LUTs more: does not fit the FX60 within 50 %)"),
        ("improved_t343", refit(imp, "improved_t343", temporal_taps=(3, 4, 3)),
         "improved with a 3-set temporal mask [3 4 3] (3 = 2 + 1: one add per tap)"),
        ("improved_s5", refit(imp, "improved_s5", spatial_taps=(3, 3, 4, 3, 3)),
         "improved with paper's spatial mask"),
        ("improved_tw9", refit(imp, "improved_tw9", tensor_taps=(1, 2, 2, 4, 4, 4, 2, 2, 1)),
         "improved with a 9-tap tensor mask (2 line-buffer rows fewer)"),
        ("improved_tw3", refit(imp, "improved_tw3", tensor_taps=(5, 6, 5)),
         "improved with paper's tensor mask"),
        ("improved_v7", imp.with_(name="improved_v7", velocity_taps=(1, 1, 1, 2, 1, 1, 1),
                                  velocity_shift=3),
         "improved with paper's velocity mask"),
        ("improved_gauss", refit(imp, "improved_gauss", spatial_taps=(1, 3, 6, 7, 6, 3, 1),
                                 tensor_taps=(1, 2, 3, 4, 5, 6, 5, 4, 3, 2, 1),
                                 velocity_taps=(1, 2, 3, 4, 4, 4, 4, 4, 3, 2, 1)),
         "improved with bell-shaped masks (taps 3, 5, 6, 7): less accurate than its "
         "power-of-two masks, and 98 constant multiplies (shift-and-add logic)"),
        ("improved_ridge", imp.with_(name="improved_ridge", ridge=True, k_max=(1 << 16) - 1),
         "improved with paper's ridge (k = RSS/28 where det < 0.5): A1, A2 19 bits"),
        ("improved_t16", refit(imp, "improved_t16", tensor_bits_x=16, tensor_bits_y=16),
         "improved with 16-bit tensors"),
        ("improved_9bit", refit(imp, "improved_9bit", derivative_shift=6, derivative_limit=255),
         "improved with 9-bit derivatives (twice the gain, limit 255): NOT buildable "
         "as is, the derivative set is 3 signed bytes in hdl/"),
        ("lownoise", low, "DER smooths the raw frames over time by [1 2 2 2 1] before "
         "its derivatives (gt: the derivative mask convolved with it, 9 taps), one "
         "11-bit derivative set straight into OFC (no temporal mask there, no stored "
         "set): 9 frames, 8 stored raw frames read, 9 bytes per pixel at the port. NOT "
         "buildable as is: hdl/ has no frame smoothing in DER"),
        ("lownoise_s121", refit(low, "lownoise_s121", frame_smoothing_taps=(1, 2, 1),
                                derivative_limit=508),
         "lownoise with the frame smoothing [1 2 1] (7 frames, 7 bytes per pixel)"),
        ("lownoise_s14641", refit(low, "lownoise_s14641", frame_smoothing_taps=(1, 4, 6, 4, 1),
                                  derivative_shift=8),
         "lownoise with the binomial frame smoothing [1 4 6 4 1] (gain 16, shift 8)"),
        ("lownoise_d10", refit(low, "lownoise_d10", derivative_shift=8, derivative_limit=511),
         "lownoise with 10-bit derivatives (half the gain, limit 511)"),
        ("lownoise_d8", refit(low, "lownoise_d8", derivative_shift=10, derivative_limit=127),
         "lownoise with byte derivatives (an eighth of the gain, limit 127)"),
    ]


#: (name, configuration, note) of every candidate, in the order printed.
CANDIDATES = _candidates()


# -- accuracy ---------------------------------------------------------------------
_DATA: dict = {}


def _yosemite():
    if "yos" not in _DATA:
        frames, names = load_frames("yosemite")
        gt = read_flo(BUNDLED["yosemite"]["gt"])
        _DATA["yos"] = (frames, names.index(BUNDLED["yosemite"]["at"]), gt,
                        yosemite_mask(gt))
    return _DATA["yos"]


def _tree():
    if "tree" not in _DATA:
        _DATA["tree"] = load_frames("translating_tree")[0]
    return _DATA["tree"]


def _centred_flow(cfg, model, frames, at):
    half = cfg.frames_needed // 2
    if at - half < 0 or at + half >= len(frames):
        raise InputError(f"configuration {cfg.name!r} needs {half} frames on each side")
    return FlowModel(cfg, model).flow(frames[at - half:at + half + 1])


def yosemite_scores(cfg, model="fixed") -> dict:
    """aae_deg, aae_std_deg, epe_px (and density, pixels) on Yosemite, published protocol."""
    frames, at, gt, mask = _yosemite()
    st = _centred_flow(cfg, model, frames, at)
    return score(st.flow_px, gt, valid=st.valid, mask=mask, border=BUNDLED["yosemite"]["border"])


def tree_stats(cfg, model="fixed", frame=TREE_FRAME, margin=TREE_MARGIN) -> dict:
    """Mean, std and median of u and v over the interior of the translating tree's flow."""
    st = _centred_flow(cfg, model, _tree(), frame)
    f = st.flow_px[margin:-margin, margin:-margin].astype(np.float64)
    u, v = f[..., 0], f[..., 1]
    return {"frame": frame, "margin": margin,
            "u_mean": float(u.mean()), "u_std": float(u.std()), "u_median": float(np.median(u)),
            "v_mean": float(v.mean()), "v_std": float(v.std()), "v_median": float(np.median(v))}


# -- hardware cost ----------------------------------------------------------------
def _dsp48(a: int, b: int) -> int:
    """DSP48 (18x18 signed) blocks of an a x b signed multiplier."""
    def pieces(w):
        return 1 if w <= 18 else math.ceil((w - 1) / 17)
    return pieces(a) * pieces(b)


def _bram18(rows: int, bits: int, width: int) -> int:
    """Block RAMs for ``rows`` line buffers of ``bits``-bit words, ``width`` deep
    (all rows of a pass side by side in one memory)."""
    return math.ceil(rows * bits / BRAM_WIDTH) * math.ceil(width / BRAM_DEPTH)


def hardware_cost(cfg: FlowConfig, width: int = 640, height: int = 480) -> dict:
    """What the flow core of ``cfg`` costs, mirroring ``hdl/`` (see the module doc).

    - ``line_buffers``: per vertical pass, ``rows`` (taps - 1) of ``bits`` per
      pixel (DER's: the smoothed frame, 8 bits with no frame smoothing, and gt; the pass's input word: ``ridgeflow.hdl.stream.window.VerticalWindow``), ``bits x
      width`` in all, and BRAM18 at 1024 x 18.
    - ``memory``: stored frames (8-bit pixels; ``derivative_window - 1``),
      stored derivative sets (``derivative_sets - 1``, 3 derivatives of
      ``derivative_bits``), capacity and traffic in bits per pixel with external
      stores (read every stored value once per pixel, write the new frame and
      the new derivative set once); ``port`` the bytes per pixel at the
      stores' memory port, with the stores' word sizes
      (:func:`ridgeflow.golden.flow.memory_traffic.memory_port_bytes`).
    - ``multipliers``: the variable multiplies of ``ridgeflow.hdl.flow.pipeline`` and
      ``ridgeflow.hdl.flow.ridge`` with their operand widths (the RSS and K datapath only with
      the ridge on), ``dsp48`` the DSP48 (18x18) blocks they need.
    - ``constant_multiplies``: per stage, the mask taps (times channels and
      passes) that are not positive powers of two.  ``hdl/`` builds each from
      shifts and adds of its signed digits (:func:`ridgeflow.hdl.arith.fixed.const_dot`,
      :func:`ridgeflow.hdl.arith.fixed.const_multiply`): LUTs, no DSP48 (the first build
      multiplied by them and Yosys gave each a DSP48: ``paper`` 66 of its 89).
    - ``dividers``: two pipelined dividers of ``quotient_bits`` stages.
    - ``flush_rows``: the sum of the vertical radii, the rows by which the last
      output row lags the last input row (the passes flush one after the other).
    - ``vblank_lines``: blanking lines between frames with which the source is
      never stalled: each vertical pass blocks its input only while it flushes
      its own ``r`` rows, so the largest radius plus one line (measured with
      ``ridgeflow sim --stage flow --config improved --crop 48x32``: input
      stalls with 4 lines, none with 6); both configurations run stall-free on
      the harness's 10 lines.
    """
    iv = cfg.intervals
    d_bits = iv["derivative"].bits
    set_bits = 3 * d_bits
    flow_bits = iv["flow"].bits
    smoothed_bits = (255 * sum(abs(t) for t in cfg.frame_smoothing_taps)).bit_length()
    r = lambda taps: (len(taps) - 1) // 2  # noqa: E731
    passes = [
        ("derivative_y", len(cfg.derivative_taps) - 1, smoothed_bits + d_bits,
         "smoothed pixel + gt"),
        ("spatial_y", len(cfg.spatial_taps) - 1, 3 * cfg.spatial_bits_x, "3 x spatial_bits_x"),
        ("tensor_y", len(cfg.tensor_taps) - 1, 6 * cfg.tensor_bits_x, "6 x tensor_bits_x"),
        ("ridge_feedback", 1, 2 * flow_bits, "raw (u, v) of the row above"),
        ("velocity_y", len(cfg.velocity_taps) - 1, 2 * iv["velocity_x"].bits + 1,
         "2 x velocity_x + valid"),
    ]
    lbs = [{"pass": n, "rows": rows, "bits_per_pixel": bits, "what": what,
            "bits": rows * bits * width, "bram18": _bram18(rows, bits, width)}
           for n, rows, bits, what in passes]
    frames_stored = cfg.derivative_window - 1
    sets_stored = cfg.derivative_sets - 1
    capacity = 8 * frames_stored + set_bits * sets_stored
    traffic = {"frames_read": 8 * frames_stored, "frame_write": 8,
               "sets_read": set_bits * sets_stored, "set_write": set_bits if sets_stored else 0}
    s_bits = iv["spatial"].bits
    t_bits = cfg.tensor_bits_y
    a_bits = iv["a"].bits
    mults = [("tensor products gx*gx .. gy*gt", 6, s_bits, s_bits),
             ("T1*T2, T4*T4, T6*T4, T5*T4", 4, t_bits, t_bits)]
    if cfg.ridge:
        nb = iv["neighbour"].bits
        mults += [("T5*Un, T6*Vn", 2, t_bits, nb),
                  ("Un*Un, Vn*Vn, Un*Vn", 3, nb, nb),
                  ("T1*UnUn, T2*VnVn, T4*UnVn", 3, t_bits, 2 * nb),
                  ("K = RSS * mul (7-bit constant)", 1, iv["rss"].bits, 7)]
    mults += [("A1*A2", 1, a_bits, a_bits), ("T5*A2, T6*A1", 2, t_bits, a_bits)]
    mlist = [{"what": w, "count": n, "operands": f"{a}x{b}", "dsp48": n * _dsp48(a, b),
              "over_18_bits": a > 18 or b > 18} for w, n, a, b in mults]
    # Constant taps that are not positive powers of two: shift-and-add logic in hdl/.
    def odd(taps):
        return sum(1 for t in taps if t and not (t > 0 and t & (t - 1) == 0))
    # DER: the frame smoothing (one channel), gx and gy on the smoothed frame, gt.
    const = {"derivative": (odd(cfg.frame_smoothing_taps) + 2 * odd(cfg.derivative_taps)
                            + odd(cfg.gt_taps)),
             "temporal": 3 * odd(cfg.temporal_taps),
             "spatial": 2 * 3 * odd(cfg.spatial_taps),
             "tensor": 2 * 6 * odd(cfg.tensor_taps),
             "velocity": 2 * 2 * odd(cfg.velocity_taps)}
    radii = [r(cfg.derivative_taps), r(cfg.spatial_taps), r(cfg.tensor_taps),
             r(cfg.velocity_taps)]
    flush_rows = sum(radii)
    vblank = max(radii) + 1
    bram = sum(lb["bram18"] for lb in lbs)
    dsp = sum(m["dsp48"] for m in mlist)
    return {
        "width": width, "height": height,
        "frames_needed": cfg.frames_needed,
        "line_buffers": lbs,
        "line_buffer_rows": sum(lb["rows"] for lb in lbs),
        "line_buffer_bits_per_column": sum(lb["rows"] * lb["bits_per_pixel"] for lb in lbs),
        "bram18": bram,
        "memory": {"stored_frames": frames_stored, "stored_derivative_sets": sets_stored,
                   "derivative_bits": d_bits, "derivative_set_bits": set_bits,
                   "capacity_bits_per_pixel": capacity,
                   "capacity_mbytes": capacity * width * height / 8 / 2 ** 20,
                   "traffic_bits_per_pixel": sum(traffic.values()),
                   "traffic": traffic,
                   "port": memory_port_bytes(cfg)},
        "multipliers": mlist,
        "multiplier_count": sum(m["count"] for m in mlist),
        "dsp48": dsp,
        "constant_multiplies": const,
        "dividers": {"count": 2, "stages": cfg.quotient_bits,
                     "numerator_bits": iv["numerator"].bits, "denominator_bits": iv["det"].bits},
        "flush_rows": flush_rows,
        "vblank_lines": vblank,
        "fps_100mhz_10_lines": 100e6 / (width * height + 10 * width),
        "fits_fx60": bram <= FX60["bram18"] and dsp <= FX60["dsp48"],
    }


# -- the sweep --------------------------------------------------------------------
def sweep(names=None, width=640, height=480) -> list[dict]:
    rows = []
    for name, cfg, note in CANDIDATES:
        if names and name not in names:
            continue
        t0 = time.perf_counter()
        row = {"name": name, "note": note,
               "changed": {f.name: getattr(cfg, f.name) for f in fields(cfg)
                           if f.name != "name"
                           and getattr(CONFIGS["paper"], f.name) != getattr(cfg, f.name)},
               "yosemite": {}, "tree": {}}
        for model in ("fixed", "float"):
            y = yosemite_scores(cfg, model)
            row["yosemite"][model] = {k: y[k] for k in ("aae_deg", "aae_std_deg", "epe_px",
                                                        "density", "pixels")}
            row["tree"][model] = tree_stats(cfg, model)
        row["cost"] = hardware_cost(cfg, width, height)
        row["seconds"] = round(time.perf_counter() - t0, 2)
        rows.append(row)
    return rows
