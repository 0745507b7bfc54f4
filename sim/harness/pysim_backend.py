"""Run a stage top in Amaranth's simulator, cycle by cycle, as real video would.

The timing model (shared with the Verilator backend, ``sim/verilator/``):

- cycle ``c`` counts clock cycles from 0 (after reset);
- the source presents the pixels of all frames in order; while a pixel waits
  it holds ``valid`` low at cycle ``c`` when ``pattern.gap(c)`` (input gaps);
  after the last pixel of a frame is transferred it idles for ``vblank *
  width`` cycles (vertical blanking) before the next frame's first pixel;
  ``width``/``height`` sideband inputs take each frame's size when its first
  pixel is presented;
- the sink holds ``ready`` low at cycle ``c`` when ``pattern.hold(c)``;
- a transfer happens on a rising edge with ``valid`` and ``ready`` high.

Statistics: ``cycles`` (until the last output transfer, inclusive),
``pixels`` (input transfers), ``first_in``/``last_in`` (cycles of the first
and last input transfer), ``first_out`` (of the first output transfer), ``blank_cycles`` (blanking the source inserted
between them), ``input_stall_cycles`` (cycles with input ``valid`` high and
``ready`` low) and ``gap_cycles`` (gaps the pattern inserted).
"""

from __future__ import annotations

import time

import numpy as np
from amaranth.sim import Simulator

from ridgeflow.sim.payload_codec import fields

__all__ = ["run_frames", "run_words", "split_frames"]


def _flag_offsets(stream):
    fs = fields(stream.payload.shape())
    data_fields = [v for k, v in fs.items() if k == "data" or k.startswith("data.")]
    off = min(v[0] for v in data_fields)
    width = sum(v[1] for v in data_fields)
    return off, width, fs["sof"][0], fs["eol"][0]


def run_frames(top, frames, pattern, vblank=10, vcd=None, gtkw=None, traces=(),
               timeout_factor=20, progress=None, extra_setup=None):
    """Stream ``frames`` (list of (H, W) arrays of data words) through ``top``.

    Returns ``(outputs, stats)``: ``outputs`` is the list of output frames
    ((H, W) uint64 arrays of data words), split by the output's sof/eol.
    ``extra_setup(sim, top)``, if given, is called before the run (background
    testbenches that watch internal signals).
    """
    d_off, d_w, sof_off, eol_off = _flag_offsets(top.i)
    d_mask = (1 << d_w) - 1
    words, sizes = [], []
    for f in frames:
        h, w = f.shape
        flat = [int(x) for x in np.asarray(f).ravel()]
        for idx, x in enumerate(flat):
            word = (x & d_mask) << d_off
            if idx == 0:
                word |= 1 << sof_off
            if idx % w == w - 1:
                word |= 1 << eol_off
            words.append(word)
        sizes.append((w, h))
    frame_end = np.cumsum([w * h for w, h in sizes]).tolist()
    ends = {e: (vblank * w, sizes[i + 1] if i + 1 < len(sizes) else None)
            for i, (e, (w, h)) in enumerate(zip(frame_end, sizes))}
    return _simulate(top, words, ends, len(words), pattern, sizes[0] if sizes else None,
                     vcd, gtkw, traces, timeout_factor, progress, extra_setup)


def run_words(top, pixels, n_out, pattern=None, vblank_after=0, timeout_factor=20):
    """Stream raw ``(data, sof, eol)`` pixels (possibly malformed) through ``top``.

    The source idles ``vblank_after`` cycles after every pixel that is followed
    by a ``sof`` pixel (and after the last).  Collects ``n_out`` output pixels;
    returns ``(outputs, stats)`` like :func:`run_frames`.
    """
    from ridgeflow.sim.harness.stall import StallPattern
    d_off, d_w, sof_off, eol_off = _flag_offsets(top.i)
    words = [((int(d) & ((1 << d_w) - 1)) << d_off) | (int(sof) << sof_off)
             | (int(eol) << eol_off) for d, sof, eol in pixels]
    ends = {k + 1: (vblank_after, None) for k in range(len(pixels))
            if k + 1 == len(pixels) or pixels[k + 1][1]}
    return _simulate(top, words, ends, n_out, pattern or StallPattern(), None, None, None,
                     (), timeout_factor, None)


def _simulate(top, words, ends, n_out, pattern, first_size, vcd, gtkw, traces,
              timeout_factor, progress, extra_setup=None):
    """The cycle loop: ``ends[k] = (blank cycles, next frame size)`` after input ``k``."""
    od_off, od_w, osof_off, oeol_off = _flag_offsets(top.o)
    od_mask = (1 << od_w) - 1
    n = len(words)
    limit = timeout_factor * max(n, n_out) + 100000
    out_words, stats = [], {}
    has_size = hasattr(top, "width") and hasattr(top, "height") and first_size is not None

    async def bench(ctx):
        c = k = blank = 0
        first_in = last_in = first_out = None
        stalls = gaps = blank_total = 0
        blank_at_last = 0
        payload_i = top.i.payload.as_value()
        payload_o = top.o.payload.as_value()
        if has_size:
            ctx.set(top.width, first_size[0])
            ctx.set(top.height, first_size[1])
        while len(out_words) < n_out:
            if c > limit:
                raise TimeoutError(f"{len(out_words)} of {n_out} output pixels after {c} cycles")
            valid = 0
            if blank > 0:
                blank -= 1
                blank_total += 1
            elif k < n:
                if pattern.gap(c):
                    gaps += 1
                else:
                    valid = 1
                    ctx.set(payload_i, words[k])
            ctx.set(top.i.valid, valid)
            ready = 0 if pattern.hold(c) else 1
            ctx.set(top.o.ready, ready)
            _, _, i_ready, o_valid, o_payload = await ctx.tick().sample(
                top.i.ready, top.o.valid, payload_o)
            if valid and i_ready:
                if first_in is None:
                    first_in = c
                last_in = c
                blank_at_last = blank_total
                k += 1
                if k in ends:
                    blank, size = ends[k]
                    if has_size and size is not None:
                        ctx.set(top.width, size[0])
                        ctx.set(top.height, size[1])
            elif valid:
                stalls += 1
            if o_valid and ready:
                if first_out is None:
                    first_out = c
                out_words.append(o_payload)
                if progress is not None:
                    progress(len(out_words), n_out)
            c += 1
        stats.update(cycles=c, pixels=k, first_in=first_in, last_in=last_in, first_out=first_out,
                     blank_cycles=blank_at_last, input_stall_cycles=stalls, gap_cycles=gaps)

    sim = Simulator(top)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    if extra_setup is not None:
        extra_setup(sim, top)
    t0 = time.perf_counter()
    if vcd is not None:
        with sim.write_vcd(vcd, gtkw_file=gtkw, traces=list(traces)):
            sim.run()
    else:
        sim.run()
    stats["wall_seconds"] = time.perf_counter() - t0
    return split_frames(out_words, od_off, od_mask, osof_off, oeol_off), stats


def split_frames(words, d_off, d_mask, sof_off, eol_off):
    """Output frames from payload words, checking the sof/eol framing."""
    frames, rows, row = [], None, []
    for idx, word in enumerate(words):
        if (word >> sof_off) & 1:
            if row:
                raise ValueError(f"output sof in the middle of a row at pixel {idx}")
            if rows is not None:
                frames.append(rows)
            rows = []
        elif rows is None:
            raise ValueError("the first output pixel has no sof")
        row.append((word >> d_off) & d_mask)
        if (word >> eol_off) & 1:
            if rows and len(row) != len(rows[0]):
                raise ValueError(f"output row of {len(row)} pixels in a frame "
                                 f"{len(rows[0])} wide at pixel {idx}")
            rows.append(row)
            row = []
    if row:
        raise ValueError("the last output row has no eol")
    if rows is not None:
        frames.append(rows)
    return [np.array(f, dtype=np.uint64) for f in frames]
