"""``ridgeflow sweep``: accuracy and hardware cost of candidate configurations.

The command parses and prints; the work is :mod:`ridgeflow.sim.sweep`.
"""

from __future__ import annotations

import json

from ridgeflow.sim.errors import InputError

from ridgeflow.sim.sweep import TREE_FRAME, TREE_MARGIN, FX60, CANDIDATES, sweep
from ridgeflow.sim.cli.options import add_command
from ridgeflow.sim import sweep as sweep_module

__all__ = ["add_parser"]


def add_parser(sub):
    p = add_command(sub, "sweep", __doc__, "accuracy and hardware cost of candidate configurations", sweep_module.__doc__)
    p.add_argument("--only", default=None,
                   help="comma-separated candidate names (default: all of "
                        + ", ".join(n for n, _, _ in CANDIDATES) + ")")
    p.add_argument("--size", default="640x480",
                   help="frame size WxH the hardware cost is computed for (default 640x480)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_sweep)


def _size(text):
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--size must be WxH, not {text!r}") from None
    if w < 1 or h < 1:
        raise InputError(f"--size must be positive, not {text!r}")
    return w, h


def run_sweep(args):
    names = None
    if args.only:
        names = [n.strip() for n in args.only.split(",") if n.strip()]
        known = [n for n, _, _ in CANDIDATES]
        bad = [n for n in names if n not in known]
        if bad:
            raise InputError(f"unknown candidate {bad[0]!r} (known: {', '.join(known)})")
    w, h = _size(args.size)
    rows = sweep(names, w, h)
    if args.json:
        print(json.dumps({"candidates": rows, "fx60": FX60}))
        return
    print(f"Yosemite (yos9, sky and 8-pixel border excluded); translating tree frame "
          f"{TREE_FRAME}, interior {TREE_MARGIN} px; hardware at {w}x{h}")
    print(f"{'candidate':16s} {'fixed AAE':>9s} {'std':>6s} {'EPE':>6s} {'float AAE':>9s} "
          f"{'std':>6s} {'EPE':>6s} | {'tree u':>6s} {'u std':>6s} {'v':>6s} {'v std':>6s} | "
          f"{'frames':>6s} {'mem b/px':>8s} {'port B/px':>9s} {'LB rows':>7s} {'LB b/col':>8s} {'BRAM':>5s} "
          f"{'mults':>5s} {'DSP':>4s} {'const':>5s} {'>18b':>4s} {'vblank':>6s}")
    for r in rows:
        yf, yr, tf, c = r["yosemite"]["fixed"], r["yosemite"]["float"], r["tree"]["fixed"], \
            r["cost"]
        wide = sum(m["count"] for m in c["multipliers"] if m["over_18_bits"])
        print(f"{r['name']:16s} {yf['aae_deg']:9.3f} {yf['aae_std_deg']:6.2f} "
              f"{yf['epe_px']:6.3f} {yr['aae_deg']:9.3f} {yr['aae_std_deg']:6.2f} "
              f"{yr['epe_px']:6.3f} | {tf['u_mean']:6.3f} {tf['u_std']:6.3f} "
              f"{tf['v_mean']:6.3f} {tf['v_std']:6.3f} | {c['frames_needed']:6d} "
              f"{c['memory']['traffic_bits_per_pixel']:8d} "
              f"{c['memory']['port']['bytes_per_pixel']:9d} {c['line_buffer_rows']:7d} "
              f"{c['line_buffer_bits_per_column']:8d} {c['bram18']:5d} "
              f"{c['multiplier_count']:5d} {c['dsp48']:4d} {sum(c['constant_multiplies'].values()):5d} "
              f"{wide:4d} {c['vblank_lines']:6d}")
    print("mem b/px: external-memory traffic per pixel (stored frames and derivative sets "
          "read, new ones written, in bits of the values); port B/px: bytes per pixel at the "
          "stores' memory port (stored raw frames 1 byte, derivative sets 4 bytes, read "
          "and written); LB: line buffers of the vertical passes (rows, bits per "
          "column); BRAM: BRAM18 at 1024x18; DSP: DSP48 of the multipliers; const: constant "
          "multiplies of the mask taps (shifts and adds, no DSP48); >18b: multipliers with an operand over 18 bits; "
          "vblank: blanking lines the core needs not to stall its source")
    for r in rows:
        print(f"  {r['name']}: {r['note']}")
