"""cocotb tests of the exported sensor Verilog (ridgeflow.hdl.sensor.top.SensorTop) on Icarus.

Run by tests/sim/cocotb/test_cocotb_sensor.py, which exports the Verilog, builds it and passes
the geometry in the environment:

    RIDGEFLOW_CONFIG      flow configuration (paper)
    RIDGEFLOW_WIDTH/HEIGHT  frame size driven (written to frame_size)
    RIDGEFLOW_MAX_WIDTH/MAX_HEIGHT  the export's maxima
    RIDGEFLOW_MEM_BYTES   size of the AxiRam (what the stores' layout needs)
    RIDGEFLOW_STORE_BASE  the frame stores' base address in m_axi space (store_base),
                          where the AxiRam is mapped (0x10000000)
    RIDGEFLOW_VBLANK      lines of vertical blanking between frames
    RIDGEFLOW_SEED        seed of the frames and the pause generators
    RIDGEFLOW_RESET       the export's reset: aresetn (aclk, active low) or rst (clk)
    RIDGEFLOW_DRIVER_LIB  the C driver (sw/) built as a shared library, for driver_sequence

The testbench (cocotbext-axi): AxiStreamSource on s_axis_video (TUSER = start of
frame, TLAST = end of line, random pauses), AxiStreamSink on m_axis_flow (random
back-pressure; TKEEP must be all ones), AxiRam on m_axi_* (mapped at the store_base the
bench programs: an access outside it fails the test), AxiLiteMaster on s_axi_ctrl_*;
the reset (``aresetn`` active low, or ``rst``) is asserted from the first clock edge
(an ordinary write, not an Immediate one: see ``Bench``).  ``driver_sequence``
programs the sensor with the C driver itself (ctypes; its register reads and writes
are AXI4-Lite transfers of the AxiLiteMaster, through cocotb's bridge/resume).  Expected outputs:
ridgeflow.golden.sensor.frame_guard.guard_frames on the exact pixel stream driven (repaired frames,
bad flags), then ridgeflow.golden.flow.model.FlowModel per output frame (window of frames_needed),
packed with ridgeflow.sim.harness.expected.sensor_expected_words_of_stream; an output frame whose window reaches before
the first frame or includes a bad frame must have valid = 0 everywhere.
"""

from __future__ import annotations

import logging
import os
import random
import warnings

import cocotb
import numpy as np
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, RisingEdge, SimTimeoutError, with_timeout
from cocotb.utils import get_sim_time
from cocotbext.axi import (AxiBus, AxiLiteBus, AxiLiteMaster, AxiRam, AxiResp,
                           AxiStreamBus, AxiStreamFrame, AxiStreamSink, AxiStreamSource)

from ridgeflow.golden.flow.config import get_config
from ridgeflow.golden.sensor.frame_guard import guard_frames
from ridgeflow.hdl.sensor.core import SENSOR_ID, STATUS_BITS
from ridgeflow.golden.obstacle.scene import default_camera
from ridgeflow.sim.harness.expected import sensor_expected_words_of_stream

CFG = get_config(os.environ.get("RIDGEFLOW_CONFIG", "paper"))
W = int(os.environ.get("RIDGEFLOW_WIDTH", "24"))
H = int(os.environ.get("RIDGEFLOW_HEIGHT", "20"))
MAX_W = int(os.environ.get("RIDGEFLOW_MAX_WIDTH", str(W)))
MAX_H = int(os.environ.get("RIDGEFLOW_MAX_HEIGHT", str(H)))
MEM_BYTES = int(os.environ.get("RIDGEFLOW_MEM_BYTES", str(1 << 20)))
STORE_BASE = int(os.environ.get("RIDGEFLOW_STORE_BASE", str(0x1000_0000)), 0)
VBLANK = int(os.environ.get("RIDGEFLOW_VBLANK", "10"))
SEED = int(os.environ.get("RIDGEFLOW_SEED", "1"))
RESET = os.environ.get("RIDGEFLOW_RESET", "aresetn")
CLOCK_PORT, RESET_PORT = {"rst": ("clk", "rst"), "aresetn": ("aclk", "aresetn")}[RESET]
RESET_ACTIVE = int(RESET == "rst")      # the reset port's active level
FLOW_BYTES = 5                          # m_axis_flow: 40-bit TDATA, 5 TKEEP bits
N = CFG.frames_needed
# The export's obstacle pipeline: the default camera at the maxima (= the driven size).
CAMERA = default_camera(MAX_W, MAX_H)
MASK_WINDOW = N + 3          # the flow window and the 2-of-3 vote's frames

# cocotbext-axi 0.1.28 uses APIs deprecated in cocotb 2 (Task.kill, Edge, Event.data).
warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"cocotbext\.")
CLK_NS = 10
VALID_BIT = 32

# Register byte addresses (ridgeflow.hdl.sensor.core.REGISTERS).
REG = {"id": 0x00, "max_size": 0x04, "control": 0x08, "frame_size": 0x0C, "status": 0x10,
       "frames_in": 0x14, "frames_flow": 0x18, "frames_bad": 0x1C, "frames_mask": 0x20,
       "yaw": 0x24, "translation": 0x28, "store_base": 0x40, "irq_enable": 0x44,
       "irq_status": 0x48}
# The interrupt's events (irq_enable, irq_status).
IRQ = {"flow_done": 1, "mask_done": 2, "error": 4}
BIT = {name: 1 << i for i, name in enumerate(STATUS_BITS)}
GUARD_BITS = BIT["short_line"] | BIT["long_line"] | BIT["missing_sof"] | BIT["early_end"]
# Never expected in these runs: a pipeline error, an AXI error response / unknown ID /
# FIFO overflow, a frame store losing its frame alignment.
FATAL_BITS = BIT["flow_error"] | BIT["store_axi_error"] | BIT["store_sync_error"]


# -- stimulus ------------------------------------------------------------------------

def moving_frames(n, seed=SEED, w=W, h=H):
    """A smooth random texture translating by (0.6, -0.3) px per frame (uint8)."""
    import cv2
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (h + 20, w + 20)), (0, 0), 1.2)
    base = (base - base.min()) / np.ptp(base) * 230 + 10
    return [np.clip(cv2.warpAffine(base, np.float32([[1, 0, 0.6 * k - 10],
                                                      [0, 1, -0.3 * k - 10]]), (w, h)),
                    0, 255).astype(np.uint8) for k in range(n)]


def frame_lines(f):
    """One camera frame as lines: lists of (data, sof, eol)."""
    h, w = f.shape
    return [[(int(f[y, x]), int(x == 0 and y == 0), int(x == w - 1)) for x in range(w)]
            for y in range(h)]


def fix_eol(line):
    """Mark the last pixel of a line (only) as end of line."""
    return [(d, s, int(i == len(line) - 1)) for i, (d, s, _) in enumerate(line)]


# -- expectation ---------------------------------------------------------------------

def expected(pixels):
    """(expected words per output frame (None: must be all invalid), bad flags)."""
    items, bad = sensor_expected_words_of_stream(pixels, W, H, CFG)
    return [it["flow"] for it in items], bad


def expected_masks(pixels):
    """Expected obstacle masks per output frame: (mask bits, pixel valid bits, whole window)."""
    items, _ = sensor_expected_words_of_stream(pixels, W, H, CFG, CAMERA)
    return [(e["mask"], e["mask_pixel_valid"], e["mask_valid"]) for e in items]


def check_masks(got, exp):
    """Bit-exact masks; returns the number of frames with a whole window."""
    assert len(got) == len(exp), f"{len(got)} mask frames, expected {len(exp)}"
    for k, (g, (mask, valid, _)) in enumerate(zip(got, exp)):
        bad_mask = np.argwhere((g & 1).astype(bool) != mask)
        bad_valid = np.argwhere(((g >> 1) & 1).astype(bool) != valid)
        assert not len(bad_mask), f"mask frame {k}: obstacle bits differ at {bad_mask[:5].tolist()}"
        assert not len(bad_valid), f"mask frame {k}: valid bits differ at {bad_valid[:5].tolist()}"
    return sum(e[2] for e in exp)


def check_frames(log, got, exp):
    """Bit-exact comparison; a precise message for the first mismatches."""
    assert len(got) == len(exp), f"{len(got)} output frames, expected {len(exp)}"
    errors = []
    for k, (g, e) in enumerate(zip(got, exp)):
        if e is None:
            v = (g >> VALID_BIT) & 1
            if v.any():
                y, x = np.argwhere(v)[0]
                errors.append(f"frame {k} (start-up / window not whole): valid = 1 at "
                              f"{int(v.sum())} pixels, first row {y} col {x} "
                              f"word {int(g[y, x]):#012x}")
            continue
        diff = np.argwhere(g != e)
        if len(diff):
            msgs = []
            for y, x in diff[:5]:
                gv, ev = int(g[y, x]), int(e[y, x])
                msgs.append(f"row {y} col {x}: got {decode(gv)} expected {decode(ev)}")
            errors.append(f"frame {k}: {len(diff)} mismatching pixels; " + "; ".join(msgs))
    for m in errors:
        log.error("%s", m)
    assert not errors, errors[0]
    valid = [int(((g >> VALID_BIT) & 1).sum()) for g in got]
    log.info("output frames bit-exact; valid pixels per frame: %s", valid)
    return valid


def decode(word):
    u = word & 0xFFFF
    v = (word >> 16) & 0xFFFF
    u, v = u - (u >> 15 << 16), v - (v >> 15 << 16)
    return f"(u {u}, v {v}, valid {(word >> VALID_BIT) & 1}, raw {word:#012x})"


# -- the bench -----------------------------------------------------------------------

class WindowedAxiRam(AxiRam):
    """An AxiRam of ``size`` bytes at ``[base, base + size)`` of the master's address
    space (cocotbext-axi's wraps every address modulo its size).  An access outside
    the window reads 0, writes nothing and is recorded in ``outside``."""

    def __init__(self, bus, clock, reset, *, base, size, **kwargs):
        super().__init__(bus, clock, reset, size=size, **kwargs)
        self.base, self.outside = base, []

        async def write(address, data):
            if self._inside(address, len(data)):
                self.write(address - self.base, data)

        async def read(address, length):
            if self._inside(address, length):
                return self.read(address - self.base, length)
            return bytes(length)

        self.write_if._write, self.read_if._read = write, read

    def _inside(self, address, length):
        if self.base <= address and address + length <= self.base + self.size:
            return True
        self.outside.append((address, length))
        return False


def random_pauses(seed, p):
    rng = random.Random(seed)
    while True:
        yield rng.random() < p


class Bench:
    def __init__(self, dut, in_pause=0.3, out_pause=0.3, seed=SEED):
        self.dut, self.log = dut, logging.getLogger("cocotb.sensor_tb")
        self.log.setLevel(logging.INFO)
        self.clk, self.rst = getattr(dut, CLOCK_PORT), getattr(dut, RESET_PORT)
        # In reset from the first clock edge on: a scheduled write (applied in time 0's
        # ReadWrite phase), never an Immediate one.  Icarus 11 loses a vpi_put_value made
        # at time 0 before its own initialisation (iverilog issues #1041, #1111), and
        # with it the continuous assignment that reads the port: `assign rst =
        # ~aresetn;` stayed Z for the whole run, so the sensor never left (or entered)
        # reset consistently and held s_axis_video_tready at 0 from frame 0 on, while
        # the register file still answered.  (The rst export has no such assignment.)
        self.rst.value = RESET_ACTIVE
        clk, rst, level = self.clk, self.rst, {"reset_active_level": bool(RESET_ACTIVE)}
        self.source = AxiStreamSource(AxiStreamBus.from_prefix(dut, "s_axis_video"),
                                      clk, rst, **level)
        # With TKEEP the sinks count byte lanes: 5 for a flow word, 1 for a mask word.
        self.sink = AxiStreamSink(AxiStreamBus.from_prefix(dut, "m_axis_flow"), clk, rst,
                                  **level)
        self.mask_sink = AxiStreamSink(AxiStreamBus.from_prefix(dut, "m_axis_mask"), clk, rst,
                                       **level)
        assert self.sink.byte_lanes == FLOW_BYTES and self.mask_sink.byte_lanes == 1
        self.ram = WindowedAxiRam(AxiBus.from_prefix(dut, "m_axi"), clk, rst, base=STORE_BASE,
                                  size=MEM_BYTES, **level)
        self.ctrl = AxiLiteMaster(AxiLiteBus.from_prefix(dut, "s_axi_ctrl"), clk, rst, **level)
        for obj in (self.source, self.sink, self.mask_sink, self.ram.write_if, self.ram.read_if,
                    self.ctrl.write_if, self.ctrl.read_if):
            obj.log.setLevel(logging.WARNING)        # no line per frame / transfer
        if in_pause:
            self.source.set_pause_generator(random_pauses(seed * 7 + 1, in_pause))
        if out_pause:
            self.sink.set_pause_generator(random_pauses(seed * 7 + 2, out_pause))
            self.mask_sink.set_pause_generator(random_pauses(seed * 7 + 3, out_pause))
        self.out_frames = []
        self.mask_frames = []
        self.out_rows = 0          # rows of the frame being received
        self.pixels_sent = 0
        cocotb.start_soon(Clock(self.clk, CLK_NS, unit="ns").start())

    async def reset(self):
        self.rst.value = RESET_ACTIVE
        await ClockCycles(self.clk, 10)
        self.rst.value = 1 - RESET_ACTIVE
        await ClockCycles(self.clk, 5)

    # registers
    async def read(self, name):
        resp = await self.ctrl.read(REG[name], 4)
        assert resp.resp == AxiResp.OKAY, f"read {name}: response {resp.resp!r}"
        return int.from_bytes(resp.data, "little")

    async def write(self, name, value):
        resp = await self.ctrl.write(REG[name], value.to_bytes(4, "little"))
        assert resp.resp == AxiResp.OKAY, f"write {name}: response {resp.resp!r}"

    async def setup(self):
        """Reset, check the ID and the size registers, set the frame size."""
        await self.reset()
        ident = await self.read("id")
        assert ident == SENSOR_ID, f"id {ident:#010x}, expected {SENSOR_ID:#010x}"
        assert await self.read("max_size") == MAX_W | MAX_H << 16
        assert await self.read("control") == 1
        assert await self.read("frame_size") == MAX_W | MAX_H << 16        # reset value
        await self.write("frame_size", W | H << 16)
        assert await self.read("frame_size") == W | H << 16
        assert await self.read("status") == 0
        for name in ("frames_in", "frames_flow", "frames_bad"):
            assert await self.read(name) == 0, name
        await self.set_store_base()

    async def set_store_base(self):
        """Program store_base (its bits 11:0, written as ones, read 0)."""
        assert await self.read("store_base") == 0                         # reset value
        await self.write("store_base", STORE_BASE | 0xFFF)
        assert await self.read("store_base") == STORE_BASE

    # video
    async def bounded(self, awaitable, cycles, what):
        """Await with a bound in clock cycles; a hang is reported with the handshakes."""
        try:
            return await with_timeout(awaitable, cycles * CLK_NS, "ns")
        except SimTimeoutError:
            self.log.error("HANG: %s not done in %d cycles: %d pixels driven, %d output "
                           "frames (+%d rows); video tvalid=%s tready=%s, flow tvalid=%s "
                           "tready=%s", what, cycles, self.pixels_sent, len(self.out_frames),
                           self.out_rows, self.dut.s_axis_video_tvalid.value,
                           self.dut.s_axis_video_tready.value,
                           self.dut.m_axis_flow_tvalid.value, self.dut.m_axis_flow_tready.value)
            for name in ("status", "frames_in", "frames_flow", "frames_bad"):
                self.log.error("register %s = %#x", name, await self.read(name))
            raise AssertionError(f"HANG: {what} not done in {cycles} cycles") from None

    async def send_frames(self, frames_of_lines, vblank=VBLANK):
        """Drive camera frames (lists of lines), each followed by vertical blanking."""
        pixels = []
        for k, lines in enumerate(frames_of_lines):
            n = 0
            for line in lines:
                await self.source.send(AxiStreamFrame(bytes(d for d, _, _ in line),
                                                      tuser=[s for _, s, _ in line]))
                pixels.extend(line)
                n += len(line)
            # Bounded: the input is never held for long (pauses, stalls, padding).
            await self.bounded(self.source.wait(), 4 * (n + W * H) + 2000,
                               f"sending camera frame {k}")
            self.pixels_sent += n
            if vblank:
                await ClockCycles(self.clk, vblank * W)
        return pixels

    async def receive(self, n_frames, masks=False):
        """Receive ``n_frames`` output frames of H lines x W words, checking the framing
        (the flow, or with ``masks`` the obstacle masks)."""
        sink, out = (self.mask_sink, self.mask_frames) if masks else (self.sink, self.out_frames)
        while len(out) < n_frames:
            rows = []
            lanes = sink.byte_lanes
            for y in range(H):
                line = await sink.recv()
                k = len(out)
                # The sink keeps only the bytes with TKEEP = 1: a word with a clear TKEEP
                # bit would be short here.
                assert len(line.tdata) == W * lanes, \
                    f"output frame {k} row {y}: {len(line.tdata)} bytes (TKEEP = 1) up to " \
                    f"TLAST, expected {W} words of {lanes}"
                n = len(line.tdata)
                tuser = line.tuser if isinstance(line.tuser, list) else [line.tuser] * n
                sof = [i for i, u in enumerate(tuser[::lanes]) if u]
                assert sof == ([0] if y == 0 else []), \
                    f"output frame {k} row {y}: TUSER at columns {sof}"
                lane_bytes = np.frombuffer(bytes(line.tdata), np.uint8).reshape(W, lanes)
                rows.append(sum(lane_bytes[:, i].astype(np.uint64) << np.uint64(8 * i)
                                for i in range(lanes)))
                if not masks:
                    self.out_rows = y + 1
            out.append(np.array(rows, np.uint64))
            if not masks:
                self.out_rows = 0

    async def run(self, frames_of_lines, n_out=None, timeout_cycles=None):
        """Drive the frames, collect the outputs (bounded time); returns the pixels sent."""
        flat = [p for lines in frames_of_lines for line in lines for p in line]
        n_out = len(guard_frames(flat, W, H)[0]) if n_out is None else n_out
        rx = cocotb.start_soon(self.receive(len(self.out_frames) + n_out))
        rx_mask = cocotb.start_soon(self.receive(len(self.mask_frames) + n_out, masks=True))
        pixels = await self.send_frames(frames_of_lines)
        # After the last blanking the output should be (nearly) done; allow generously.
        await self.bounded(rx, timeout_cycles or (20 * (H + VBLANK) * W + 2000),
                           f"receiving {n_out} output frames")
        await self.bounded(rx_mask, timeout_cycles or (20 * (H + VBLANK) * W + 2000),
                           f"receiving {n_out} mask frames")
        # Nothing more comes out.
        await ClockCycles(self.clk, 4 * W)
        assert self.sink.empty(), "output words beyond the expected frames"
        assert self.mask_sink.empty(), "mask words beyond the expected frames"
        self.check_memory()
        return pixels

    def check_memory(self):
        """Every frame-store access fell in the AxiRam at store_base."""
        out = self.ram.outside
        assert not out, (f"{len(out)} m_axi accesses outside [{STORE_BASE:#x}, "
                         f"{STORE_BASE + MEM_BYTES:#x}), first at {out[0][0]:#x}")

    async def check_registers(self, n_in, n_bad, guard_bits, allowed=0):
        """Counters and sticky status after a run; then clear the status (write 1s).

        ``guard_bits``: the input guard's bits that must be set (and no other guard
        bit); ``allowed``: other bits that may be set (store_underrun where the input
        leaves the stores no blanking).  The clearing of the store bits themselves is
        checked by ``store_status_clear``.
        """
        status = await self.read("status")
        names = [n for n in STATUS_BITS if status & BIT[n]]
        self.log.info("status %#04x %s", status, names)
        assert status & FATAL_BITS == 0, f"status {status:#04x}: {names}"
        assert status & GUARD_BITS == guard_bits, \
            f"status {status:#04x} {names}: guard bits {status & GUARD_BITS:#x}, " \
            f"expected {guard_bits:#x}"
        assert status & ~(GUARD_BITS | allowed) == 0, f"status {status:#04x}: {names}"
        for name, want in (("frames_in", n_in), ("frames_flow", n_in), ("frames_bad", n_bad)):
            got = await self.read(name)
            assert got == want, f"register {name} = {got}, expected {want}"
        await self.write("status", status)
        after = await self.read("status")
        assert after & GUARD_BITS == 0, f"status {after:#04x} after writing {status:#04x}"
        if status & ~GUARD_BITS == 0:
            assert after == 0, f"status {after:#04x} after writing {status:#04x}"
        return status


# -- scenarios -----------------------------------------------------------------------

DAMAGED = 2           # index of the damaged camera frame
ROW = 3               # its damaged row (before the output frame starts streaming)


def clean_frames(n, seed=SEED):
    return [frame_lines(f) for f in moving_frames(n, seed)]


def scene_frames(n, scene="straight"):
    """``n`` frames of a ready-made ground-vehicle scene
    (:mod:`ridgeflow.golden.obstacle.scene`) at W x H, seen by the export's camera:
    unlike the translating texture, its ground-plane flow gives the obstacle pipeline
    an ego-motion estimate once the flow window is whole."""
    from ridgeflow.golden.obstacle.scene import render_image, scene_params
    params = scene_params(scene, width=W, height=H, frames=n)
    return [frame_lines(np.asarray(render_image(params, t), np.uint8)) for t in range(n)]


def damaged(kind, n):
    """Camera frames with one damaged frame; returns (frames of lines, guard bit)."""
    frames = clean_frames(n)
    f = frames[DAMAGED]
    if kind == "short_line":
        f[ROW] = fix_eol(f[ROW][:W - 7])
        return frames, BIT["short_line"]
    if kind == "long_line":
        extra = [(0x5A ^ i, 0, 0) for i in range(5)]
        f[ROW] = fix_eol(f[ROW] + extra)
        return frames, BIT["long_line"]
    if kind == "missing_sof":
        # The whole camera frame arrives without TUSER: dropped; the next frame is bad.
        d, _, e = f[0][0]
        f[0][0] = (d, 0, e)
        return frames, BIT["missing_sof"]
    if kind == "early_end":
        # Only ROW + 2 complete rows, then the next frame's TUSER.
        frames[DAMAGED] = f[:ROW + 2]
        return frames, BIT["early_end"]
    raise ValueError(kind)


async def run_damaged(dut, kind):
    bench = Bench(dut)
    await bench.setup()
    # Window of N frames with the damaged one at DAMAGED: outputs DAMAGED .. DAMAGED + N - 1
    # invalid; then at least two fully valid output frames after it (recovery).
    n = DAMAGED + N + 2 + (kind == "missing_sof")
    frames, bit = damaged(kind, n)
    flat = [p for lines in frames for line in lines for p in line]
    exp, bad = expected(flat)
    bench.log.info("%s: %d camera frames, %d guard frames, bad flags %s", kind, len(frames),
                   len(exp), [int(b) for b in bad])
    assert sum(bad) == 1
    d = bad.index(True)
    await bench.run(frames, n_out=len(exp))
    valid = check_frames(bench.log, bench.out_frames, exp)
    # Every output whose window includes the damaged frame: all invalid (checked above,
    # as None); the later ones valid again and bit-exact.
    assert all(v == 0 for v in valid[:d + N]), valid
    assert all(v > 0 for v in valid[d + N:]) and len(valid) >= d + N + 2, valid
    # The masks: bit-exact; every one of these has the start-up or the damaged frame
    # in its window, so all invalid.
    assert check_masks(bench.mask_frames, expected_masks(flat)) == 0
    assert not any(((g >> 1) & 1).any() for g in bench.mask_frames)
    # An early end: the guard pads the frame when the next TUSER comes, so that frame
    # follows with no blanking and the frame stores may hold it up (store_underrun).
    await bench.check_registers(len(exp), 1, bit,
                                allowed=BIT["store_underrun"] if kind == "early_end" else 0)


# -- tests ---------------------------------------------------------------------------

TIMEOUT = dict(timeout_time=2, timeout_unit="ms")    # simulated time: a last-resort bound


@cocotb.test(**TIMEOUT)
async def clean_stream(dut):
    """Mask window + 2 clean frames under random pauses and back-pressure: flow and
    obstacle masks bit-exact; the start-up outputs have valid = 0 everywhere;
    registers, counters and the ego-motion estimate."""
    bench = Bench(dut)
    await bench.setup()
    frames = clean_frames(MASK_WINDOW + 2)
    flat = await bench.run(frames)
    exp, bad = expected(flat)
    assert not any(bad)
    valid = check_frames(bench.log, bench.out_frames, exp)
    assert all(v == 0 for v in valid[:N - 1]) and all(v > 0 for v in valid[N - 1:]), valid
    masks = expected_masks(flat)
    assert check_masks(bench.mask_frames, masks) == len(exp) - MASK_WINDOW + 1
    assert any(m[1].any() for m in masks)                 # valid mask pixels were compared
    await bench.check_registers(len(exp), 0, 0)
    assert await bench.read("frames_mask") == len(exp)


@cocotb.test(**TIMEOUT)
async def short_line(dut):
    """A line of frame 2 ends 7 pixels early (TLAST at column W - 8)."""
    await run_damaged(dut, "short_line")


@cocotb.test(**TIMEOUT)
async def long_line(dut):
    """A line of frame 2 runs 5 pixels long (no TLAST at column W - 1)."""
    await run_damaged(dut, "long_line")


@cocotb.test(**TIMEOUT)
async def missing_sof(dut):
    """Frame 2 arrives without TUSER: dropped, the next frame is bad."""
    await run_damaged(dut, "missing_sof")


@cocotb.test(**TIMEOUT)
async def early_end(dut):
    """Frame 2 ends after 5 rows (TUSER of the next frame before it is complete)."""
    await run_damaged(dut, "early_end")


@cocotb.test(**TIMEOUT)
async def disabled_input_dropped(dut):
    """control.enable = 0: the video is accepted (never held) and dropped; enabled again,
    the sensor starts from the next frame as after reset."""
    bench = Bench(dut, in_pause=0.0)
    await bench.setup()
    await bench.write("control", 0)
    assert await bench.read("control") == 0
    junk = clean_frames(2, seed=SEED + 100)
    t0 = get_sim_time("ns")
    await bench.send_frames(junk, vblank=0)
    cycles = (get_sim_time("ns") - t0) / CLK_NS
    # One pixel per clock without pauses: never back-pressured (plus a few clocks).
    assert cycles <= 2 * W * H + 8, f"{cycles} cycles for {2 * W * H} dropped pixels"
    await ClockCycles(bench.clk, 20 * W)
    assert bench.sink.empty() and not bench.out_frames, "output while disabled"
    for name in ("frames_in", "frames_flow", "frames_bad", "status"):
        assert await bench.read(name) == 0, name
    await bench.write("control", 1)
    # Enabled: random pauses again.
    bench.source.set_pause_generator(random_pauses(SEED * 7 + 3, 0.3))
    frames = clean_frames(N + 1)
    flat = await bench.run(frames)
    exp, bad = expected(flat)
    valid = check_frames(bench.log, bench.out_frames, exp)
    assert all(v == 0 for v in valid[:N - 1]) and all(v > 0 for v in valid[N - 1:]), valid
    # Disabled again after the run: one more frame goes nowhere.
    await bench.write("control", 0)
    await bench.send_frames(clean_frames(1, seed=SEED + 200), vblank=0)
    await ClockCycles(bench.clk, 20 * W)
    assert bench.sink.empty(), "output while disabled"
    await bench.check_registers(len(exp), 0, 0)


@cocotb.test(**TIMEOUT)
async def store_status_clear(dut):
    """No vertical blanking and no pauses: the frame stores must hold the camera up
    (store_underrun), the output stays bit-exact; writing 1s to status clears it."""
    bench = Bench(dut, in_pause=0.0)
    await bench.setup()
    frames = clean_frames(N)
    flat = [p for lines in frames for line in lines for p in line]
    exp, _ = expected(flat)
    rx = cocotb.start_soon(bench.receive(len(exp)))
    await bench.send_frames(frames, vblank=0)
    await bench.bounded(rx, 20 * (H + VBLANK) * W + 2000, f"receiving {len(exp)} frames")
    check_frames(bench.log, bench.out_frames, exp)
    bench.check_memory()
    status = await bench.read("status")
    names = [n for n in STATUS_BITS if status & BIT[n]]
    bench.log.info("status %#04x %s", status, names)
    assert status == BIT["store_underrun"], f"status {status:#04x} {names}"
    await bench.write("status", 0xFF)
    after = await bench.read("status")
    assert after == 0, (f"status {after:#04x} "
                        f"{[n for n in STATUS_BITS if after & BIT[n]]} after writing 1s")


@cocotb.test(**TIMEOUT)
async def interrupt(dut):
    """The interrupt: with flow_done, mask_done and error enabled, an interrupt handler
    (wait for irq, read irq_status, clear what it read) sees every flow frame and every
    mask once and the short line of frame 2 as an error, while the outputs stay
    bit-exact; irq follows irq_status & irq_enable."""
    bench = Bench(dut)
    await bench.setup()
    assert int(dut.irq.value) == 0
    assert await bench.read("irq_enable") == 0 and await bench.read("irq_status") == 0
    await bench.write("irq_enable", IRQ["flow_done"] | IRQ["mask_done"] | IRQ["error"])
    seen = {name: 0 for name in IRQ}
    stop = []

    async def handler():
        while not stop:
            if not int(dut.irq.value):
                await RisingEdge(dut.irq)
            status = await bench.read("irq_status")
            assert status, "irq high with irq_status 0"
            for name, bit in IRQ.items():
                seen[name] += bool(status & bit)
            await bench.write("irq_status", status)
            await ClockCycles(bench.clk, 2)        # irq is a flip-flop behind the status

    frames, bit = damaged("short_line", DAMAGED + N + 2)
    flat = [p for lines in frames for line in lines for p in line]
    exp, _ = expected(flat)
    task = cocotb.start_soon(handler())
    await bench.run(frames, n_out=len(exp))
    await ClockCycles(bench.clk, 200)
    stop.append(True)
    check_frames(bench.log, bench.out_frames, exp)
    assert check_masks(bench.mask_frames, expected_masks(flat)) == 0
    assert seen == {"flow_done": len(exp), "mask_done": len(exp), "error": 1}, seen
    assert int(dut.irq.value) == 0 and await bench.read("irq_status") == 0
    task.cancel()
    assert await bench.read("status") & bit
    # Disabled, an event is still recorded but raises no interrupt; enabled, it does.
    await bench.write("irq_enable", 0)
    await bench.run(clean_frames(1, seed=SEED + 300))
    assert await bench.read("irq_status") == IRQ["flow_done"] | IRQ["mask_done"]
    assert int(dut.irq.value) == 0
    await bench.write("irq_enable", IRQ["mask_done"])
    await ClockCycles(bench.clk, 2)
    assert int(dut.irq.value) == 1
    await bench.write("irq_status", IRQ["mask_done"])
    await ClockCycles(bench.clk, 2)
    assert int(dut.irq.value) == 0 and await bench.read("irq_status") == IRQ["flow_done"]


# -- the C driver --------------------------------------------------------------------

class Driver:
    """The C driver of sw/ (a shared library) on the bench's AxiLiteMaster: every
    register access the driver makes is one AXI4-Lite transfer, in the driver's order
    (recorded in ``accesses``).  Each driver call runs in a cocotb bridge thread."""

    def __init__(self, bench, path):
        import ctypes
        from cocotb.task import bridge, resume
        self.ct, self.bench, self.accesses = ctypes, bench, []
        self.lib = lib = ctypes.CDLL(path)
        u32, ptr = ctypes.c_uint32, ctypes.c_void_p
        read_fn = ctypes.CFUNCTYPE(u32, ptr, u32)
        write_fn = ctypes.CFUNCTYPE(None, ptr, u32, u32)

        class Dev(ctypes.Structure):
            _fields_ = [("read32", read_fn), ("write32", write_fn), ("ctx", ptr),
                        ("max_width", u32), ("max_height", u32)]

        class Counters(ctypes.Structure):
            _fields_ = [(n, u32) for n in ("frames_in", "frames_flow", "frames_bad",
                                           "frames_mask")]

        class Ego(ctypes.Structure):
            _fields_ = [("rho", ctypes.c_int32), ("k", ctypes.c_int32)]

        self.Counters, self.Ego = Counters, Ego
        for name, res in (("ridgeflow_init", ctypes.c_int), ("ridgeflow_set_frame_size",
                                                             ctypes.c_int),
                          ("ridgeflow_set_store_base", ctypes.c_int),
                          ("ridgeflow_enable_interrupts", None),
                          ("ridgeflow_take_interrupts", u32),
                          ("ridgeflow_status", u32), ("ridgeflow_start", None),
                          ("ridgeflow_stop", None), ("ridgeflow_clear_status", None),
                          ("ridgeflow_read_counters", None), ("ridgeflow_read_ego_motion", None)):
            getattr(lib, name).restype = res

        @resume
        async def bus_read(offset):
            resp = await bench.ctrl.read(offset, 4)
            assert resp.resp == AxiResp.OKAY, f"driver read {offset:#x}: {resp.resp!r}"
            value = int.from_bytes(resp.data, "little")
            self.accesses.append(("read", offset, value))
            return value

        @resume
        async def bus_write(offset, value):
            resp = await bench.ctrl.write(offset, int(value).to_bytes(4, "little"))
            assert resp.resp == AxiResp.OKAY, f"driver write {offset:#x}: {resp.resp!r}"
            self.accesses.append(("write", offset, int(value)))

        # Kept referenced: the C side holds the function pointers.
        self._read = read_fn(lambda ctx, offset: bus_read(offset))
        self._write = write_fn(lambda ctx, offset, value: bus_write(offset, value))
        self.dev = Dev()
        lib.ridgeflow_bind(ctypes.byref(self.dev), self._read, self._write, None)
        self._call = bridge(lambda fn, *args: fn(ctypes.byref(self.dev), *args))

    async def __call__(self, name, *args):
        return await self._call(getattr(self.lib, f"ridgeflow_{name}"), *args)

    async def counters(self):
        c = self.Counters()
        await self("read_counters", self.ct.byref(c))
        return {n: getattr(c, n) for n, _ in c._fields_}

    async def ego_motion(self):
        e = self.Ego()
        await self("read_ego_motion", self.ct.byref(e))
        return e.rho, e.k


@cocotb.test(**TIMEOUT)
async def driver_sequence(dut):
    """The C driver programs the sensor (init: id, maxima, stop, clear; frame size,
    store base, the mask_done interrupt; start), mask window + 1 frames of the ``straight`` ground-vehicle scene under
    random pauses and back-pressure, then the driver reads the status, the counters
    and the ego-motion and clears the sticky flags: flow and masks bit-exact, the
    counters and the ego-motion registers as the golden models say."""
    from ridgeflow.golden.fixedpoint import saturate
    bench = Bench(dut)
    await bench.reset()
    drv = Driver(bench, os.environ["RIDGEFLOW_DRIVER_LIB"])
    assert await drv("init") == 0
    assert (drv.dev.max_width, drv.dev.max_height) == (MAX_W, MAX_H)
    st = REG["status"]
    assert [a[:2] for a in drv.accesses] == [("read", REG["id"]), ("read", REG["max_size"]),
                                             ("write", REG["control"]), ("read", st),
                                             ("write", st)], drv.accesses
    assert await bench.read("control") == 0                 # init stops the sensor
    assert await drv("set_frame_size", MAX_W + 1, H) == -2  # beyond the maxima: refused
    assert await drv("set_frame_size", W, H) == 0
    assert drv.accesses[-1] == ("write", REG["frame_size"], W | H << 16)
    assert await drv("set_store_base", STORE_BASE + 0x800) == -3    # not 4 KB aligned
    assert await drv("set_store_base", STORE_BASE) == 0
    assert drv.accesses[-1] == ("write", REG["store_base"], STORE_BASE)
    await drv("enable_interrupts", IRQ["mask_done"])
    assert drv.accesses[-1] == ("write", REG["irq_enable"], IRQ["mask_done"])
    await drv("start")
    assert drv.accesses[-1] == ("write", REG["control"], 1)

    frames = scene_frames(MASK_WINDOW + 1)
    flat = await bench.run(frames)
    exp, bad = expected(flat)
    assert not any(bad)
    valid = check_frames(bench.log, bench.out_frames, exp)
    assert all(v > 0 for v in valid[N - 1:]), valid
    masks = expected_masks(flat)
    assert check_masks(bench.mask_frames, masks) == 2
    assert any(m[1].any() for m in masks)

    status = await drv("status")
    assert status & (FATAL_BITS | GUARD_BITS) == 0, f"status {status:#x}"
    n = len(exp)
    assert await drv.counters() == {"frames_in": n, "frames_flow": n, "frames_bad": 0,
                                    "frames_mask": n}
    last = sensor_expected_words_of_stream(flat, W, H, CFG, CAMERA)[0][-1]
    assert last["rho"] is not None and last["speed_k"] is not None, \
        "no ego-motion estimate to compare"
    want = (last["rho"], int(saturate(last["speed_k"], 32)))
    assert await drv.ego_motion() == want
    # The masks raised the interrupt; taking the events clears it.
    assert int(dut.irq.value) == 1
    events = await drv("take_interrupts")
    assert events & ~IRQ["error"] == IRQ["flow_done"] | IRQ["mask_done"], f"{events:#x}"
    assert drv.accesses[-1] == ("write", REG["irq_status"], events)
    await ClockCycles(bench.clk, 2)
    assert int(dut.irq.value) == 0
    # Clearing the sticky flags the driver read (none, or store_underrun at most here).
    await drv("clear_status", status)
    assert await drv("status") == 0
    await drv("stop")
    bench.log.info("driver: %d register accesses, ego-motion %s", len(drv.accesses), want)
