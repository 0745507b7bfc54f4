"""Stream test support for Amaranth's built-in simulator.

Testbenches use the async API of Amaranth 0.5 (``sim.add_testbench`` with
``ctx.set`` / ``ctx.get`` / ``await ctx.tick()``).  Sources insert random gaps
(``valid`` low) and sinks random back-pressure (``ready`` low), each cycle with
probability ``stall``, from a seeded :class:`numpy.random.Generator`, so every
run is reproducible.  Payloads are plain Python data: ints, dicts for struct
layouts, lists for array layouts (numpy integers are accepted on input).

Typical use::

    payloads, sideband = frames_to_payloads([f0, f1], width=dut.width, height=dut.height)
    out = run_stream(dut, payloads, len(payloads), stall_in=0.3, stall_out=0.3, seed=1,
                     sideband=sideband)
    frames = payloads_to_frames(out)
"""

from __future__ import annotations

import numpy as np
from amaranth.hdl import Value
from amaranth.lib import data
from amaranth.sim import Simulator

__all__ = [
    "to_python", "stream_source", "stream_sink", "run_stream", "record_transfers",
    "frame_to_payloads", "frames_to_payloads", "payloads_to_frames",
]


def to_python(value):
    """Convert a sampled value (int or :class:`amaranth.lib.data.Const`) to plain data."""
    if isinstance(value, data.Const):
        layout = data.Layout.cast(value.shape())
        if isinstance(layout, data.ArrayLayout):
            return [to_python(value[k]) for k in range(layout.length)]
        return {name: to_python(value[name]) for name, _field in layout}
    if isinstance(value, (bool, np.bool_)):
        return int(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    return value


def _plain(value):
    """Numpy scalars/arrays to ints/lists, recursively (for ``ctx.set``)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return int(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    return value


def _decode(payload, raw):
    """Plain data of a payload from its raw bit pattern ``raw``."""
    if isinstance(payload, data.View):
        return to_python(payload.shape().from_bits(raw))
    shape = Value.cast(payload).shape()
    if shape.signed and (raw >> (shape.width - 1)) & 1:
        return raw - (1 << shape.width)
    return raw


def _stalls(rng, stall):
    return rng is not None and stall > 0.0


async def stream_source(ctx, stream, payloads, rng=None, stall=0.0, *, sideband=None):
    """Send ``payloads`` on ``stream`` (drive ``valid``/``payload``, watch ``ready``).

    Before each payload, every cycle is a gap with probability ``stall``
    (drawn from ``rng``); during gaps the payload lines carry random bits, so
    a sink that samples without ``valid`` is caught.  Once ``valid`` is high
    it stays high with a stable payload until the transfer.

    ``sideband``, if given, is a sequence aligned with ``payloads`` whose
    items are ``None`` or a sequence of ``(signal, value)`` pairs applied just
    before that payload is presented (e.g. the frame geometry at a frame's
    first pixel; signals are not hashable, hence pairs rather than a dict).
    """
    raw = Value.cast(stream.payload)
    width = len(raw)
    for index, payload in enumerate(payloads):
        if _stalls(rng, stall):
            while rng.random() < stall:
                ctx.set(stream.valid, 0)
                if width:
                    ctx.set(raw, int(rng.integers(0, 1 << width)) if width < 63
                            else int.from_bytes(rng.bytes((width + 7) // 8)) % (1 << width))
                await ctx.tick()
        if sideband is not None and sideband[index]:
            for signal, value in sideband[index]:
                ctx.set(signal, _plain(value))
        ctx.set(stream.payload, _plain(payload))
        ctx.set(stream.valid, 1)
        # (A plain loop rather than ``.until()``: a source still waiting when the
        # simulation ends must not leave an async generator to be finalised.)
        while True:
            _, _, ready = await ctx.tick().sample(stream.ready)
            if ready:
                break
    ctx.set(stream.valid, 0)


async def stream_sink(ctx, stream, n, rng=None, stall=0.0, *, timeout=None):
    """Receive ``n`` payloads from ``stream`` and return them as plain data.

    Each cycle ``ready`` is low with probability ``stall``.  Checks the stream
    rules on the way: a payload offered (``valid`` high) and not taken must
    still be offered, unchanged, in the next cycle.  Raises
    :exc:`TimeoutError` after ``timeout`` cycles without ``n`` transfers.
    """
    out = []
    cycles = 0
    held = None
    while len(out) < n:
        ready = not (_stalls(rng, stall) and rng.random() < stall)
        ctx.set(stream.ready, ready)
        _, _, valid, payload = await ctx.tick().sample(
            stream.valid, Value.cast(stream.payload).as_unsigned())
        if held is not None:
            assert valid, f"valid dropped without a transfer after {len(out)} payloads"
            assert payload == held, (f"payload changed without a transfer after {len(out)} "
                                     f"payloads: {held:#x} -> {payload:#x}")
        held = None
        if valid and ready:
            out.append(_decode(stream.payload, payload))
        elif valid:
            held = payload
        cycles += 1
        if timeout is not None and cycles > timeout:
            raise TimeoutError(f"only {len(out)} of {n} payloads received in {timeout} cycles")
    ctx.set(stream.ready, 0)
    return out


def record_transfers(rec):
    """An ``extra_setup`` for :func:`run_stream` that records transfer cycles into ``rec``.

    ``rec["i"]`` / ``rec["o"]``: the cycles of every transfer on ``dut.i`` /
    ``dut.o``; ``rec["blocked"]``: the cycles ``dut.i`` was valid but not ready.
    """
    for key in ("i", "o", "blocked"):
        rec.setdefault(key, [])

    def setup(sim, dut):
        async def monitor(ctx):
            cycle = 0
            async for _, _, iv, ir, ov, orr in ctx.tick().sample(
                    dut.i.valid, dut.i.ready, dut.o.valid, dut.o.ready):
                if iv and ir:
                    rec["i"].append(cycle)
                if iv and not ir:
                    rec["blocked"].append(cycle)
                if ov and orr:
                    rec["o"].append(cycle)
                cycle += 1
        sim.add_testbench(monitor, background=True)
    return setup


def run_stream(dut, inputs, n_out, stall_in=0.0, stall_out=0.0, seed=0, extra_setup=None,
               vcd=None, *, sideband=None, timeout=None, idle_check=16):
    """Simulate ``dut`` (members ``i`` and ``o``): feed ``inputs``, return ``n_out`` outputs.

    Parameters
    ----------
    dut : :class:`~amaranth.lib.wiring.Component`
        Block with an input stream ``i`` and an output stream ``o``.
    inputs : sequence
        Payloads for ``i`` (plain data).
    n_out : int
        Number of payloads to collect from ``o``.
    stall_in, stall_out : float
        Per-cycle probability of an input gap / of output back-pressure.
    seed : int
        Seed of the generators (one for each side, derived from ``seed``).
    extra_setup : callable, optional
        ``extra_setup(sim, dut)`` is called before the run (add testbenches,
        set sideband inputs with ``sim.add_testbench``...).
    vcd : str, optional
        Write a waveform to this file (halves the simulation speed).
    sideband : sequence, optional
        See :func:`stream_source`.
    timeout : int, optional
        Cycle limit of the sink; default ``50 * (len(inputs) + n_out) + 1000``.
    idle_check : int
        After the last output, keep ``ready`` high this many cycles and fail
        if anything more comes out.

    Returns
    -------
    list
        The ``n_out`` output payloads as plain data.

    Raises
    ------
    AssertionError
        If the block emits more than ``n_out`` payloads, breaks the stream
        rules, or did not accept all inputs.
    TimeoutError
        If fewer than ``n_out`` payloads come out in time.
    """
    inputs = list(inputs)
    if timeout is None:
        timeout = 50 * (len(inputs) + n_out) + 1000
    rng_in = np.random.default_rng([seed, 1])
    rng_out = np.random.default_rng([seed, 2])
    state = {"sent": False, "out": None}

    async def source(ctx):
        await stream_source(ctx, dut.i, inputs, rng_in, stall_in, sideband=sideband)
        state["sent"] = True

    async def sink(ctx):
        state["out"] = await stream_sink(ctx, dut.o, n_out, rng_out, stall_out, timeout=timeout)
        ctx.set(dut.o.ready, 1)
        for cycle in range(idle_check):
            _, _, valid = await ctx.tick().sample(dut.o.valid)
            assert not valid, f"unexpected output {cycle + 1} cycles after the last expected one"

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(source, background=True)
    sim.add_testbench(sink)
    if extra_setup is not None:
        extra_setup(sim, dut)
    if vcd is not None:
        with sim.write_vcd(vcd):
            sim.run()
    else:
        sim.run()
    assert state["sent"], "the block did not accept all its inputs"
    return state["out"]


def frame_to_payloads(frame):
    """Pixel payloads (``{"data", "sof", "eol"}`` dicts) of one frame, row-major.

    ``frame`` is a 2-D array-like (rows of pixel data; a pixel may be an int,
    or a dict/list for struct/array data).
    """
    rows = [list(row) for row in frame]
    out = []
    for y, row in enumerate(rows):
        for x, value in enumerate(row):
            out.append({"data": _plain(value), "sof": int(x == 0 and y == 0),
                        "eol": int(x == len(row) - 1)})
    return out


def frames_to_payloads(frames, *, width=None, height=None):
    """Concatenate the payloads of several frames.

    Returns ``(payloads, sideband)``; ``sideband`` sets the ``width`` and
    ``height`` signals (when given) at each frame's first pixel, for
    :func:`run_stream`.
    """
    payloads, sideband = [], []
    for frame in frames:
        rows = [list(row) for row in frame]
        items = frame_to_payloads(rows)
        side = []
        if width is not None:
            side.append((width, len(rows[0])))
        if height is not None:
            side.append((height, len(rows)))
        sideband += [side or None] + [None] * (len(items) - 1)
        payloads += items
    return payloads, sideband


def payloads_to_frames(payloads):
    """Split pixel payloads into frames (lists of rows of ``data``) by their flags.

    Raises :exc:`ValueError` if the flags do not describe whole, rectangular
    frames (the first payload must have ``sof``; every frame's rows must be
    of equal length and end with ``eol``; ``sof`` only at a row start).
    """
    frames = []
    row = []
    for index, p in enumerate(payloads):
        if p["sof"]:
            if row:
                raise ValueError(f"sof in the middle of a row at payload {index}")
            frames.append([])
        elif not frames:
            raise ValueError("the first payload has no sof")
        row.append(p["data"])
        if p["eol"]:
            if frames[-1] and len(row) != len(frames[-1][0]):
                raise ValueError(f"row of {len(row)} pixels in a frame {len(frames[-1][0])} "
                                 f"wide at payload {index}")
            frames[-1].append(row)
            row = []
    if row:
        raise ValueError("the last row has no eol")
    return frames


def ready_is_registered(dut, payload, *, setup=()):
    """Check that ``dut.i.ready`` does not follow ``dut.o.ready`` combinationally.

    Holds ``o.ready`` low and offers ``payload`` on ``i`` until ``i.ready``
    drops (the block is full), then raises ``o.ready`` and looks at
    ``i.ready`` again *before* the next clock edge.  Returns ``True`` if it
    stayed low.  ``setup`` is a sequence of ``(signal, value)`` pairs set
    first (e.g. the frame geometry).  Raises :exc:`TimeoutError` if the
    block never fills up in 10000 clocks.
    """
    result = {}

    async def bench(ctx):
        for signal, value in setup:
            ctx.set(signal, value)
        ctx.set(dut.o.ready, 0)
        ctx.set(dut.i.payload, _plain(payload))
        ctx.set(dut.i.valid, 1)
        for _ in range(10000):
            if not ctx.get(dut.i.ready):
                break
            await ctx.tick()
        else:
            raise TimeoutError("the block never stopped accepting input")
        ctx.set(dut.o.ready, 1)
        result["registered"] = not ctx.get(dut.i.ready)

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    return result["registered"]
