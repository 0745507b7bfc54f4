"""The sensor's frame stores in external memory, behind one AXI4 master port.

:class:`ExternalFrameStores` holds the stores of the sensor (camera -> raw
store -> DER -> derivative store -> OFC, and, with the obstacle pipeline,
its spatial majority -> history store -> temporal vote) in one memory; each store presents
the interface of :class:`~ridgeflow.hdl.memory.frame_store.OnChipFrameStore` (input ``*_i`` of
the current frame, output ``*_o`` of :func:`~ridgeflow.hdl.memory.frame_store.stored_layout`:
``data[0]`` the oldest stored frame ... ``data[depth - 1]`` the previous one,
``data[depth]`` the current pixel), so a store drops in where the on-chip one
was::

    camera -> raw_i   raw_o -> Derivatives.i   Derivatives.o -> der_i   der_o -> FlowPipeline.i

Memory layout
-------------
Ring buffers of frame *slots*; a slot holds one frame, row-major, pixels packed
without gaps from the slot's start; slot sizes are rounded up to 4 KB.  Every address
is offset by the run-time input ``base`` (4 KB aligned: its bits 11:0 are ignored),
which each store takes when it starts a frame::

    base_raw + s * slot_raw   s = 0 .. raw_depth      raw frames, 1 byte per pixel
    base_der + s * slot_der   s = 0 .. der_depth      derivative sets, 4 bytes per pixel
                                                      (gx, gy, gt, 0: the 24-bit set padded)
    base_hist + s * slot_hist s = 0 .. hist_depth     vote history (majority pixels),
                                                      1 byte per pixel, after the others

Frame ``n`` of a store (counted from its first frame) is written to slot
``n mod (depth + 1)``, while the store's read channel ``k`` (``k = 1 ..
depth``: frame ``t - k``) reads slot ``(n - k) mod (depth + 1)``: one slot
written while ``depth`` are read.  Bursts of ``burst_beats`` beats start at
multiples of the burst size from the slot's start, so none crosses a 4 KB
boundary (``burst_beats * data_width / 8 <= 4096`` is required); a frame whose
size is not a multiple of the burst ends with one shorter burst, and its last
beat, if partial, is written with only its pixels' byte strobes set.

Channels and ordering
---------------------
Six read channels by default (raw t-1 .. t-4: ``ARID`` 0..3, der t-1 .. t-2:
``ARID`` 4..5; the history store's follow), each with a prefetch FIFO of
``prefetch_bursts`` bursts, all of them regions of one memory
(:class:`~ridgeflow.hdl.memory.shared_fifos.SharedFIFOs`: at 256 bits a FIFO of
its own would take 8 RAMB16 whatever its depth); a channel requests a burst
only when its FIFO has room for it besides the bursts already requested, so
the read data is never held (``RREADY`` = 1) and the outstanding reads are
bounded by the FIFOs (``prefetch_bursts`` per channel).  One write channel
per store (raw: ``AWID`` 0, der: ``AWID`` 1, hist: 2) with a write buffer of
``write_bursts`` bursts each, issuing full bursts as soon as they are
buffered and a final partial burst at a frame's end.  AR and AW/W are
arbitrated round robin (:class:`~ridgeflow.hdl.memory.axi_arbiter.AXI4Arbiter`).

The pixel side of a store is lockstep: a pixel passes (from ``*_i`` to
``*_o``, and into the write buffer) in a clock in which the current pixel,
the stored pixel of every read channel and room in the write buffer are all
there; otherwise the output waits (``valid`` low).  It never outputs wrong
data, and gives the same output under any input gaps, output back-pressure
or memory stalls.  The decision is a gate on flip-flops: the input and
the completed beats into the write buffer each pass a
:class:`~ridgeflow.hdl.stream.skid_buffer.SkidBuffer` (their ``ready`` is a
register), the output's ``ready`` is the consumer's input skid buffer's,
each read channel's current beat is a register of its own (taken from its
FIFO when the previous one is used up, shifted down a lane per pixel, so
the stored pixel is its low lane and "there" is a flip-flop), and the
frame's end and a beat's last lane are flags set one pixel ahead.  Latency: a pixel on
``*_i`` is on ``*_o`` 2 clocks later at the earliest (the input skid buffer
and the output register).  Throughput: one pixel per clock while the memory
keeps up (see *Bandwidth*).

Hazards: the read channel of frame t-1 starts fetching frame ``n - 1`` (for
output frame ``n``, from the slot just written) only when frame ``n - 1`` is
completely written, i.e. all its write responses (B) are in; the channels of
t-2 .. t-depth read frames that are complete by then, so each fetches its
part of the next output frame as soon as it has requested all of the
current one (one frame ahead at most, FIFO room permitting).  No channel
reads the slot being written: frame ``n``'s slot is the one frame ``n - 1 -
depth`` was read from, and every read of that frame has returned before frame
``n``'s first pixel passes.  So the t-1 prefetch of a frame runs in the
vertical blanking before it (see *Blanking* below).

Start-up: the first ``depth`` frames of a store read slots not yet written:
their stored values are whatever the memory holds (not 0 as on chip);
consumers discard those frames by count, as they already do
(:func:`~ridgeflow.hdl.flow.stage_tops.startup_frames`: the DER stage's first 4 outputs, the
OFC's first 2).

Geometry: a frame has ``width * height`` pixels (run-time inputs, >= 1 each);
a store counts pixels to find a frame's end, and latches the size when it
starts prefetching a frame (at the previous frame's write completion; for the
first frame, at its first pixel), so change the size only with the stores
in reset.  ``sof``/``eol`` pass through; a ``sof`` that is not where the count
expects a frame's first pixel sets ``sync_error``.

Bandwidth
---------
Per pixel, with the default depths (4 raw frames, 2 derivative sets)::

    stream               read         written
    raw frame t          -            1 byte
    raw frames t-1..t-4  4 bytes      -
    der set t            -            4 bytes (3 + 1 padding)
    der sets t-1, t-2    8 bytes      -
    total                12 bytes     5 bytes        = 17 bytes per pixel

With the obstacle pipeline's history store (2 frames) the sensor reads 14 bytes
and writes 6 per pixel (``paper`` and ``improved``, both 2 stored derivative
sets; a 5-set temporal mask, 4 stored sets, would read 22 and need 256 bits).
AXI4's read and write data channels are separate: with ``DB = data_width / 8``
bytes per beat, a pixel costs ``12 / DB`` R beats and ``5 / DB`` W beats
(64 bits: 1.5 and 0.625; 128: 0.75 and 0.31; 256: 0.375 and 0.16; 512: 0.19
and 0.08).  The pixels per clock ``ppc`` a store pair can reach is bounded by

- the read data bus: ``ppc <= DB / 12`` (R carries one beat per clock);
- the write data bus: ``ppc <= DB / 5 * B / (B + 1)`` (one idle clock per burst
  of ``B = burst_beats`` beats only when a channel's bursts follow back to back);
- the memory's read concurrency: with at most ``N`` outstanding read bursts
  and a round trip of ``L`` clocks (read latency plus the burst): ``ppc <=
  N * B * DB / (12 * (L + B))``;
- a channel's prefetch: each reader keeps ``(prefetch_bursts - 1) * B`` beats
  requested ahead, a channel of ``c`` bytes per pixel needs
  ``ppc * c / DB * (L + 6 * B) <= (prefetch_bursts - 1) * B`` (six readers
  share R, so a burst may wait behind five others);

and 1.  With ``B`` = 16, ``N`` = 8, ``prefetch_bursts`` = 4 the read bus
is the bound: 0.667 pixels per clock at 64 bits, 1 from 128 bits up (R 75 %
busy at 128, 37.5 % at 256).

Measured (both stores streaming at once, coupled as in the sensor: the
derivative stream follows the raw output 2 rows + 19 clocks behind; memory:
:mod:`ridgeflow.sim.harness.axi_memory_model` / ``sim/harness/verilator/axi_memory.h``, at most 8
outstanding read and 8 write bursts, write latency = read latency, no stalls;
``burst_beats`` 16, ``prefetch_bursts`` 4; pixels per clock within frames,
the slower store, frames after the first)::

    640x480, 10 lines of vertical blanking (Verilator, the C++ model):
    data_width   latency 0   latency 32   latency 100
    64           0.668       0.668        0.667
    128          1.000       1.000        1.000
    256          1.000       1.000        1.000

    64x16, 12 lines (Amaranth's simulator, the Python model):
    64           0.640       0.638        0.615
    128          1.000       1.000        1.000
    256          1.000       1.000        1.000

(Small frames beat the bus bound at 64 bits: the prefetch FIFOs fill in the
blanking and hold a good part of a frame.)  With 30 % random memory stalls
(every READY, and each new R beat and B response, held back 30 % of the
cycles) at 640x480: 256 bits 1.000 (latency 100); 128 bits 0.932 (latency
32 and 100: R, 70 % available, carries 0.93 pixels' worth of 0.75 beats).

Blanking
--------
Between frame ``n - 1``'s last pixel and frame ``n``'s first output: the last
write burst (buffer, arbitration, up to ``B`` W beats), the write latency
``Lw``, the B response, then the t-1 channel's first burst (AR, read latency
``L``, FIFO): about ``T = Lw + L + 3 B + 5`` clocks; measured (640-pixel
rows, no blanking) at 128 and 256 bits ``T = 2 L + 53`` with ``Lw = L``: 53,
117, 226 clocks at latency 0, 32, 100 (at 64 bits the bus is saturated and
the backlog adds to it: 158, 190, 254).  The raw store needs ``ceil(T /
width)`` lines of vertical blanking not to stall the camera; the derivative
store gets the camera's blanking less DER's flush of its last rows (2 rows +
19 clocks), so the camera needs ``ceil(T / width) + 3`` lines: 4 lines at
640 pixels up to about 290 clocks of latency; 10 lines up to about
``(7 * width - 53) / 2`` clocks (2200 at 640).

Resources
---------
FIFO memory: the read FIFOs in one memory of ``readers * prefetch_bursts *
burst_beats`` beats of ``data_width`` bits (384 with the defaults: 4 RAMB16
at 128 bits, 8 at 256 on Virtex-4, with two staged beats per channel in
registers), and the write buffers, ``write_bursts * burst_beats`` beats
(plus ``data_width / 8`` strobe bits per beat) per store, in one more such
memory (4 RAMB16 at 128 bits, 8 at 256; two staged beats per store);
registers: per store an input skid buffer (two pixels), the output
register, a write skid buffer of two beats (data, the beat's last lane, from
which its strobes are made behind it, and a last-beat flag) and the current
beat of each read channel (``data_width`` bits);
logic: the burst
counters, the lane multiplexers of the stores (``data_width / 8`` 8-bit
lanes, ``data_width / 32`` 32-bit lanes), one 12x12 multiplier (``width *
height``).

Status
------
``underrun`` (sticky, per read channel) and ``write_stall`` (sticky, per
store) say the memory held the pixel side up, counted from each store's
second frame on (the first frame always waits for its prefetch); they stay 0
when the memory keeps up and the blanking is long enough.  ``raw_frames`` /
``der_frames`` count frames completely written.  ``axi_error`` flags an error
response, an unknown ID or a read FIFO overflow.
"""

from amaranth.hdl import Cat, Const, Module, Mux, Shape, Signal, Value, unsigned
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.memory.axi4 import AXI4Signature, burst_layout, write_beat_layout
from ridgeflow.hdl.memory.axi_arbiter import AXI4Arbiter
from ridgeflow.hdl.memory.burst_reader import BurstReader
from ridgeflow.hdl.memory.burst_writer import BurstWriter
from ridgeflow.hdl.flow.derivatives import derivative_layout
from ridgeflow.hdl.memory.frame_store import stored_layout
from ridgeflow.hdl.stream.pixel import pixel_layout, pixel_signature
from ridgeflow.hdl.memory.shared_fifos import SharedFIFOs, SharedWriteFront
from ridgeflow.hdl.stream.skid_buffer import SkidBuffer

__all__ = ["ExternalFrameStores", "AxiFrameStore", "slot_bytes"]

PAGE = 4096


def slot_bytes(max_width, max_height, bytes_per_pixel):
    """Bytes of one frame slot: the largest frame, rounded up to 4 KB."""
    n = max_width * max_height * bytes_per_pixel
    return -(-n // PAGE) * PAGE


class AxiFrameStore(wiring.Component):
    """One frame store in external memory (the pixel side, its readers and its writer).

    Used by :class:`ExternalFrameStores`, which connects the burst channels
    to one AXI4 port; see there for the behaviour.

    Parameters
    ----------
    shape : shape-like
        Pixel data.
    depth : int
        Stored frames (read channels), >= 1; ``depth + 1`` slots.
    lane_bytes : int
        Bytes a pixel occupies in memory (a power of two, at least the shape's
        bytes; 1 for 8-bit pixels, 4 for derivative sets).
    base : int
        Byte address of slot 0 (4 KB aligned), relative to the run-time ``base``
        input.
    slot_bytes : int
        Bytes per slot (a multiple of 4 KB).
    max_pixels : int
    data_width, addr_width, burst_beats, prefetch_bursts, write_bursts : int

    Members
    -------
    i : In(pixel_signature(shape))
    o : Out(pixel_signature(stored_layout(shape, depth)))
    npix : In(range(max_pixels + 1))
        Pixels per frame (``width * height``).
    base : In(addr_width)
        Byte offset of the whole store (bits 11:0 ignored), taken when the store
        starts a frame: that frame's writes and the reads of the frames behind it
        that its channels request from then on use it.
    ar : Out(stream.Signature(burst_layout(addr_width))).array(depth)
        ``ar[k - 1]``: the read channel of frame t-k.
    beats : In(stream.Signature(unsigned(data_width))).array(depth)
        ``beats[k - 1]``: channel t-k's prefetched beats (its region of the
        :class:`~ridgeflow.hdl.memory.shared_fifos.SharedFIFOs`), taken in lockstep.
    wq : Out(stream.Signature(unsigned(data_width + data_width // 8)))
        Packed beats (data, then strobes) into this store's write buffer (its
        region of the write :class:`~ridgeflow.hdl.memory.shared_fifos.SharedFIFOs`, through
        :class:`~ridgeflow.hdl.memory.shared_fifos.SharedWriteFront`).
    wq_room : In(1)
        The write buffer is not full.
    wbeats : In(stream.Signature(unsigned(data_width + data_width // 8)))
        The write buffer's output, to this store's writer.
    aw : Out(stream.Signature(burst_layout(addr_width)))
    w : Out(stream.Signature(write_beat_layout(data_width)))
    b : In(1)
    frames : Out(16)
        Frames completely written.
    underrun : Out(depth)
        Sticky: bit ``k - 1``, channel t-k had no data when a pixel waited.
    write_stall : Out(1)
        Sticky: the write side held a waiting pixel (write buffer full, or the
        previous frame not yet acknowledged).
    sync_error : Out(1)
        Sticky: an input ``sof`` not at the counted frame start.
    clear : In(1)
        Clears the sticky flags.
    """

    def __init__(self, *, shape, depth, lane_bytes, base, slot_bytes, max_pixels,
                 data_width, addr_width, burst_beats, prefetch_bursts, write_bursts):
        self._shape = shape
        self.depth, self.slots = depth, depth + 1
        self.lane_bytes, self.slot0, self.slot_bytes = lane_bytes, base, slot_bytes
        self.max_pixels = max_pixels
        self.data_width, self.addr_width = data_width, addr_width
        self.burst_beats = burst_beats
        self.prefetch_bursts, self.write_bursts = prefetch_bursts, write_bursts
        self.lanes = data_width // 8 // lane_bytes
        self.max_beats = -(-max_pixels // self.lanes)
        super().__init__({
            "i": In(pixel_signature(shape)),
            "o": Out(pixel_signature(stored_layout(shape, depth))),
            "npix": In(range(max_pixels + 1)),
            "base": In(addr_width),
            "ar": Out(stream.Signature(burst_layout(addr_width))).array(depth),
            "beats": In(stream.Signature(unsigned(data_width))).array(depth),
            "wq": Out(stream.Signature(unsigned(data_width + data_width // 8))),
            "wq_room": In(1),
            "wbeats": In(stream.Signature(unsigned(data_width + data_width // 8))),
            "aw": Out(stream.Signature(burst_layout(addr_width))),
            "w": Out(stream.Signature(write_beat_layout(data_width))),
            "b": In(1),
            "frames": Out(16),
            "underrun": Out(depth),
            "write_stall": Out(1),
            "sync_error": Out(1),
            "clear": In(1),
        })

    def slot_address(self, s):
        """Byte address of slot ``s`` relative to the run-time ``base``."""
        return self.slot0 + s * self.slot_bytes

    def _address(self, m, slot, page, name):
        """``page`` (bits 31:12 of the run-time base) + the address of slot ``slot``:
        a 4 KB-aligned address (the adder is ``addr_width - 12`` bits wide)."""
        offset = Signal(self.addr_width - 12, name=f"{name}_offset")
        with m.Switch(slot):
            for s in range(self.slots):
                with m.Case(s):
                    m.d.comb += offset.eq(self.slot_address(s) >> 12)
        addr = Signal(self.addr_width, name=f"{name}_addr")
        m.d.comb += addr.eq(Cat(Const(0, 12), (page + offset)[:self.addr_width - 12]))
        return addr

    def elaborate(self, platform):
        m = Module()
        D, N, P = self.depth, self.slots, self.lanes
        bits = Shape.cast(self._shape).width
        lane_bits = 8 * self.lane_bytes
        B = self.burst_beats

        readers = []
        for k in range(1, D + 1):
            rd = BurstReader(data_width=self.data_width, addr_width=self.addr_width,
                             burst_beats=B, fifo_beats=self.prefetch_bursts * B,
                             max_beats=self.max_beats)
            m.submodules[f"reader_t{k}"] = rd
            wiring.connect(m, rd.ar, wiring.flipped(self.ar[k - 1]))
            m.d.comb += rd.pop.eq(self.beats[k - 1].valid & self.beats[k - 1].ready)
            readers.append(rd)
        m.submodules.writer = wr = BurstWriter(data_width=self.data_width,
                                               addr_width=self.addr_width, burst_beats=B,
                                               fifo_beats=self.write_bursts * B)
        wiring.connect(m, wr.aw, wiring.flipped(self.aw))
        wiring.connect(m, wr.w, wiring.flipped(self.w))
        m.d.comb += wr.b.eq(self.b)
        wiring.connect(m, wiring.flipped(self.wbeats), wr.beats)

        m.submodules.skid = skid = SkidBuffer(pixel_layout(self._shape))
        wiring.connect(m, wiring.flipped(self.i), skid.i)
        p = skid.o.payload
        cur = Value.cast(p.data)

        # --- Frame control.  The pixel side and the writer start frame n when
        # frame n - 1 is completely written (frame 0: at its first pixel).
        seen = Signal()             # the first pixel has arrived (the geometry is set)
        started = Signal()
        running = Signal()          # the current frame's writer is started
        armed = Signal()            # a frame has been written: status flags count
        wslot = Signal(range(N))    # slot of the frame to start next
        npix_m1 = Signal(range(self.max_pixels + 1))
        with m.If(skid.o.valid):
            m.d.sync += seen.eq(1)
        advance = Signal()
        m.d.comb += advance.eq((seen & ~started) | wr.complete)
        with m.If(wr.complete):
            m.d.sync += [self.frames.eq(self.frames + 1), armed.eq(1)]
        m.d.comb += wr.start.eq(advance)
        # The run-time base, taken at the frame's start (in that clock the writer's
        # run and any reader starting with it take the input itself).
        page = Signal(self.addr_width - 12)
        cur_page = Signal(self.addr_width - 12)
        m.d.comb += [cur_page.eq(Mux(advance, self.base[12:], page)),
                     wr.addr.eq(self._address(m, wslot, cur_page, "write"))]
        with m.If(advance):
            m.d.sync += [started.eq(1), running.eq(1), npix_m1.eq(self.npix - 1),
                         wslot.eq(Mux(wslot == N - 1, 0, wslot + 1)), page.eq(self.base[12:])]

        # Read channel k fetches frame f - k for output frame f (its epoch f)
        # once it has requested all of epoch f - 1 and frame f - k is written.
        # With W frames written (frame W is the one being written): k = 1
        # starts epoch f = W (the hazard rule), k >= 2 may run one ahead,
        # f <= W + 1.  Since a channel starts epochs W or W + 1 only, the frame
        # it reads is 1 .. N - 1 frames before W: never in W's slot.
        shift = P.bit_length() - 1
        beats = Signal(range(self.max_beats + 1))
        m.d.comb += beats.eq((self.npix + (P - 1)) >> shift)
        written = self.frames[:4]
        for k, rd in enumerate(readers, start=1):
            epochs = Signal(4, name=f"epochs_t{k}")      # epochs started, mod 16
            rslot = Signal(range(N), name=f"rslot_t{k}", init=(-k) % N)
            lead = Signal(4, name=f"lead_t{k}")
            m.d.comb += lead.eq(epochs - written)
            allowed = (lead == 0) if k == 1 else (lead <= 1)
            m.d.comb += [rd.start.eq(seen & ~rd.busy & allowed), rd.beats.eq(beats)]
            m.d.comb += rd.addr.eq(self._address(m, rslot, cur_page, f"read_t{k}"))
            with m.If(rd.start):
                m.d.sync += [epochs.eq(epochs + 1), rslot.eq(Mux(rslot == N - 1, 0, rslot + 1))]

        # --- The lockstep pixel side.  Whether a pixel passes (`go`) is a gate
        # on flip-flops: the completed beats leave through a skid buffer (its
        # `ready` is a register), the output's `ready` is the downstream
        # stage's skid buffer's, the read channels' current beats are
        # registers here, and the frame's end and a beat's last lane are flags
        # computed one pixel ahead.
        lane = Signal(range(P))
        count = Signal(range(self.max_pixels))
        acc = Signal(self.data_width)
        frame_end = Signal()            # == (count == npix_m1)
        pop = Signal()                  # == (lane == P - 1) | frame_end: a beat is complete
        # The flags after a pixel passes, from registers only (`go` merely
        # enables them), and after `advance` (which never comes in a clock
        # of `go`: a run completes only after its frame's last pixel passed,
        # and then count and lane are 0: count == npix - 1 iff npix == 1).
        count_inc = Signal.like(count)
        end_next = Signal()
        end_start = Signal()
        m.d.comb += [
            count_inc.eq(count + 1),
            end_next.eq(Mux(frame_end, npix_m1 == 0, count_inc == npix_m1)),
            end_start.eq(self.npix == 1),
        ]

        # A beat, its last lane (the strobes are made from it behind the skid
        # buffer: log2 P bits per entry instead of data_width / 8) and whether it
        # is the frame's last one.
        lane_w = max(1, (P - 1).bit_length())
        m.submodules.wskid = wskid = SkidBuffer(unsigned(self.data_width + lane_w + 1))

        ce = Signal()
        go = Signal()
        base = Signal()                 # the pixel may pass, as far as all else goes
        # Each read channel's current beat, taken from its FIFO as the previous
        # one is used up and shifted down a lane per pixel: the stored pixel is
        # always its low lane (no lane multiplexer on the FIFO's output stage).
        cbeat = [Signal(self.data_width, name=f"beat_t{k}") for k in range(1, D + 1)]
        cvalid = [Signal(name=f"beat_valid_t{k}") for k in range(1, D + 1)]
        have = Cat(*cvalid).all()
        m.d.comb += [
            # The output register is free (the downstream stage's input skid
            # buffer's ready is a register).
            ce.eq(~self.o.valid | self.o.ready),
            base.eq(ce & running & skid.o.valid & have),
            # A completed beat goes into the write skid buffer in the same clock.
            go.eq(base & (~pop | wskid.i.ready)),
            skid.o.ready.eq(go),
        ]
        for k, b in enumerate(self.beats):
            fill = Signal(name=f"fill_t{k + 1}")     # the current beat is empty or used up
            m.d.comb += [fill.eq(~cvalid[k] | (go & pop)), b.ready.eq(fill)]
            with m.If(fill):
                m.d.sync += [cvalid[k].eq(b.valid), cbeat[k].eq(b.payload)]
            with m.Elif(go):
                m.d.sync += cbeat[k].eq(cbeat[k] >> lane_bits)

        # Write side: the current pixel into its lane of the beat being packed.
        pixel_lane = Cat(cur, Const(0, lane_bits - bits)) if lane_bits > bits else cur
        beat = [Mux(lane == j, pixel_lane, acc.word_select(j, lane_bits)) for j in range(P)]
        ones = Const((1 << self.lane_bytes) - 1, self.lane_bytes)
        w_data = wskid.o.payload[:self.data_width]
        w_lane = wskid.o.payload[self.data_width:self.data_width + lane_w]
        strb = [ones] + [Mux(j <= w_lane, ones, 0) for j in range(1, P)]
        m.d.comb += [
            wskid.i.valid.eq(base & pop),
            wskid.i.payload.eq(Cat(*beat, Const(0, lane_w) if P == 1 else lane, frame_end)),
            # The write buffer (through the write front) takes the skid's beats.
            self.wq.valid.eq(wskid.o.valid),
            self.wq.payload.eq(Cat(w_data, *strb)),
            wskid.o.ready.eq(self.wq.ready),
            wr.pushed.eq(self.wq.valid & self.wq.ready),
            wr.pushed_last.eq(wskid.o.payload[-1]),
        ]
        with m.If(go):
            m.d.sync += [acc.word_select(lane, lane_bits).eq(pixel_lane),
                         lane.eq(Mux(pop, 0, lane + 1)),
                         count.eq(Mux(frame_end, 0, count_inc)),
                         frame_end.eq(end_next),
                         pop.eq(Mux(pop, P == 1, lane == P - 2) | end_next)]
            with m.If(frame_end):
                m.d.sync += running.eq(0)
        with m.Elif(advance):
            m.d.sync += [frame_end.eq(end_start), pop.eq((P == 1) | end_start)]

        # Output: stored pixels (oldest first) and the current one.
        stored = [cbeat[k - 1][:bits] for k in range(D, 0, -1)]
        with m.If(ce):
            m.d.sync += self.o.valid.eq(go)
            with m.If(go):
                m.d.sync += [self.o.payload.data.as_value().eq(Cat(*stored, cur)),
                             self.o.payload.sof.eq(p.sof), self.o.payload.eol.eq(p.eol)]

        # --- Status.
        waiting = armed & skid.o.valid & ce
        with m.If(self.clear):
            m.d.sync += [self.underrun.eq(0), self.write_stall.eq(0), self.sync_error.eq(0)]
        with m.Else():
            for k, b in enumerate(self.beats):
                with m.If(waiting & running & ~cvalid[k]):
                    m.d.sync += self.underrun[k].eq(1)
            with m.If(waiting & (~running | ~self.wq_room)):
                m.d.sync += self.write_stall.eq(1)
            with m.If(go & (p.sof != (count == 0))):
                m.d.sync += self.sync_error.eq(1)
        return m


class ExternalFrameStores(wiring.Component):
    """The raw-frame store, the derivative store and the vote history store, on one AXI4 port.

    Parameters
    ----------
    max_width, max_height : int
        Largest frame, 1..4096 each (sizes the slots).
    data_width : int
        AXI data bus width in bits: 64, 128, 256 or 512.
    addr_width : int
        AXI address width, 12..64; the stores must fit below ``2 ** addr_width``.
    id_width : int
        AXI ID width; enough for one ID per read channel
        (``raw_depth + der_depth + hist_depth`` IDs).
    base_raw : int
        Byte address of the raw store's slot 0 (4 KB aligned).
    base_der : int or None
        Byte address of the derivative store's slot 0 (4 KB aligned); by
        default right after the raw store.
    burst_beats : int
        Beats per full burst: a power of two, 1..256, and at most 4 KB
        (``burst_beats * data_width / 8 <= 4096``).
    prefetch_bursts : int
        Depth of each read channel's prefetch FIFO in bursts (>= 2 to overlap a
        burst's latency with the consumption of another).
    write_bursts : int
        Depth of each write buffer in bursts (>= 2 to fill one while the
        other is written).
    raw_depth, der_depth : int
        Stored frames per store: 4 raw frames (the derivative taps minus one),
        2 derivative sets (``derivative_sets - 1``; 0 leaves the derivative
        store out, for configurations without temporal smoothing).
    hist_depth : int
        Frames of the obstacle pipeline's vote history (``temporal_frames -
        1``; 0, the default: no history store).  Its pixels are
        ``hist_shape`` (at most 8 bits, one byte each in memory), in slots
        right after the derivative store's (or the raw store's).
    hist_shape : shape-like
        Pixel of the history store (:func:`~ridgeflow.hdl.obstacle.spatial_majority.majority_layout`).

    Members
    -------
    raw_i : In(pixel_signature(unsigned(8)))
        Camera pixels.
    raw_o : Out(pixel_signature(stored_layout(unsigned(8), raw_depth)))
        F(t-4) .. F(t) in lockstep: to :class:`~ridgeflow.hdl.flow.derivatives.Derivatives`.
    der_i : In(pixel_signature(derivative_layout()))
        The derivative sets from :class:`~ridgeflow.hdl.flow.derivatives.Derivatives`.
    der_o : Out(pixel_signature(stored_layout(derivative_layout(), der_depth)))
        D(t-2) .. D(t) in lockstep: to :class:`~ridgeflow.hdl.flow.pipeline.FlowPipeline`.
    hist_i, hist_o : with ``hist_depth``
        The vote's input pixels, and the same with the ``hist_depth`` frames
        before (:func:`~ridgeflow.hdl.memory.frame_store.stored_layout`), to
        :class:`~ridgeflow.hdl.obstacle.temporal_vote.TemporalVote`.
    width, height : In(range(max + 1))
        Frame size (all stores), constant while running.
    base : In(addr_width)
        Run-time byte offset of every store address (4 KB aligned: bits 11:0 are
        ignored), taken by each store when it starts a frame; the regions span
        ``[base, base + memory_bytes)`` (addresses wrap at ``2 ** addr_width``).
    axi : Out(AXI4Signature(addr_width=..., data_width=..., id_width=...))
        AXI4 master.
    raw_frames, der_frames, hist_frames : Out(16)
        Frames completely written (and acknowledged) per store.
    underrun : Out(raw_depth + der_depth + hist_depth)
        Sticky per read channel, ``ARID`` order: raw t-1..t-4, der t-1.., hist t-1..
    write_stall : Out(stores)
        Sticky per store (bit 0 raw, bit 1 der, then hist; ``AWID`` order).
    sync_error : Out(stores)
        Sticky per store: an input ``sof`` where the pixel count did not expect it.
    axi_error : Out(1)
        Sticky: an error response, an unknown ID, or read data beyond the request.
    clear : In(1)
        Clears the sticky flags.
    """

    def __init__(self, max_width, max_height, data_width=256, addr_width=32, id_width=4,
                 base_raw=0, base_der=None, burst_beats=16, prefetch_bursts=4, write_bursts=2,
                 *, raw_depth=4, der_depth=2, hist_depth=0, hist_shape=None):
        for name, v in (("max_width", max_width), ("max_height", max_height)):
            if not isinstance(v, int) or not 1 <= v <= 4096:
                raise ValueError(f"{name} must be an integer in [1, 4096], not {v!r}")
        if data_width not in (64, 128, 256, 512):
            raise ValueError(f"data_width must be 64, 128, 256 or 512, not {data_width!r}")
        if not isinstance(addr_width, int) or not 12 <= addr_width <= 64:
            raise ValueError(f"addr_width must be an integer in [12, 64], not {addr_width!r}")
        if not isinstance(raw_depth, int) or raw_depth < 1:
            raise ValueError(f"raw_depth must be a positive integer, not {raw_depth!r}")
        if not isinstance(der_depth, int) or der_depth < 0:
            raise ValueError(f"der_depth must be a non-negative integer, not {der_depth!r}")
        if not isinstance(hist_depth, int) or hist_depth < 0:
            raise ValueError(f"hist_depth must be a non-negative integer, not {hist_depth!r}")
        if hist_depth:
            try:
                hist_bits = Shape.cast(hist_shape).width
            except TypeError:
                raise TypeError(f"hist_shape must be a shape-like object, not {hist_shape!r}") \
                    from None
            if not 1 <= hist_bits <= 8:
                raise ValueError(f"hist_shape must be 1 to 8 bits wide, not {hist_bits}")
        readers = raw_depth + der_depth + hist_depth
        if not isinstance(id_width, int) or not 1 <= id_width <= 16 or 2 ** id_width < readers:
            raise ValueError(f"id_width must be an integer in [1, 16] giving at least "
                             f"{readers} IDs (one per read channel), not {id_width!r}")
        if not isinstance(burst_beats, int) or not 1 <= burst_beats <= 256 \
                or burst_beats & (burst_beats - 1):
            raise ValueError(f"burst_beats must be a power of two in [1, 256], not {burst_beats!r}")
        if burst_beats * data_width // 8 > PAGE:
            raise ValueError(f"a burst of {burst_beats} beats of {data_width} bits is "
                             f"{burst_beats * data_width // 8} bytes, more than the 4 KB an "
                             f"AXI burst may span")
        for name, v in (("prefetch_bursts", prefetch_bursts), ("write_bursts", write_bursts)):
            if not isinstance(v, int) or not 1 <= v <= 64:
                raise ValueError(f"{name} must be an integer in [1, 64], not {v!r}")
        self.max_width, self.max_height = max_width, max_height
        self.data_width, self.addr_width, self.id_width = data_width, addr_width, id_width
        self.burst_beats = burst_beats
        self.prefetch_bursts, self.write_bursts = prefetch_bursts, write_bursts
        self.raw_depth, self.der_depth, self.hist_depth = raw_depth, der_depth, hist_depth
        self.hist_shape = hist_shape
        self.slot_raw = slot_bytes(max_width, max_height, 1)
        self.slot_der = slot_bytes(max_width, max_height, 4)
        self.slot_hist = slot_bytes(max_width, max_height, 1)
        for name, v in (("base_raw", base_raw), ("base_der", base_der)):
            if v is None and name == "base_der":
                continue
            if not isinstance(v, int) or v < 0 or v % PAGE:
                raise ValueError(f"{name} must be a non-negative multiple of 4096, not {v!r}")
        if base_der is None:
            base_der = base_raw + (raw_depth + 1) * self.slot_raw
        self.base_raw, self.base_der = base_raw, base_der
        regions = [("raw", base_raw, (raw_depth + 1) * self.slot_raw)]
        if der_depth:
            regions.append(("der", base_der, (der_depth + 1) * self.slot_der))
        self.base_hist = None
        if hist_depth:
            self.base_hist = max(start + size for _, start, size in regions)
            regions.append(("hist", self.base_hist, (hist_depth + 1) * self.slot_hist))
        for name, start, size in regions:
            if start + size > 2 ** addr_width:
                raise ValueError(f"the {name} store [{start:#x}, {start + size:#x}) does not fit "
                                 f"in {addr_width} address bits")
        if der_depth:
            (_, a, na), (_, b, nb) = regions[:2]
            if a < b + nb and b < a + na:
                raise ValueError(f"the raw store [{a:#x}, {a + na:#x}) and the derivative store "
                                 f"[{b:#x}, {b + nb:#x}) overlap")
        self.regions = {name: (start, size) for name, start, size in regions}
        self.store_names = [name for name, _, _ in regions]

        members = {
            "raw_i": In(pixel_signature(unsigned(8))),
            "raw_o": Out(pixel_signature(stored_layout(unsigned(8), raw_depth))),
        }
        if der_depth:
            members.update({
                "der_i": In(pixel_signature(derivative_layout())),
                "der_o": Out(pixel_signature(stored_layout(derivative_layout(), der_depth))),
            })
        if hist_depth:
            members.update({
                "hist_i": In(pixel_signature(hist_shape)),
                "hist_o": Out(pixel_signature(stored_layout(hist_shape, hist_depth))),
            })
        members.update({
            "width": In(range(max_width + 1)),
            "height": In(range(max_height + 1)),
            "base": In(addr_width),
            "axi": Out(AXI4Signature(addr_width=addr_width, data_width=data_width,
                                     id_width=id_width)),
        })
        for name in self.store_names:
            members[f"{name}_frames"] = Out(16)
        members.update({
            "underrun": Out(readers),
            "write_stall": Out(len(regions)),
            "sync_error": Out(len(regions)),
            "axi_error": Out(1),
            "clear": In(1),
        })
        super().__init__(members)

    @property
    def memory_bytes(self):
        """End of the highest store region (the memory the stores need from the
        run-time ``base``)."""
        return max(start + size for start, size in self.regions.values())

    def elaborate(self, platform):
        m = Module()
        max_pixels = self.max_width * self.max_height
        common = dict(max_pixels=max_pixels, data_width=self.data_width,
                      addr_width=self.addr_width, burst_beats=self.burst_beats,
                      prefetch_bursts=self.prefetch_bursts, write_bursts=self.write_bursts)
        stores = [("raw", AxiFrameStore(shape=unsigned(8), depth=self.raw_depth, lane_bytes=1,
                                        base=self.base_raw, slot_bytes=self.slot_raw, **common))]
        if self.der_depth:
            stores.append(("der", AxiFrameStore(shape=derivative_layout(), depth=self.der_depth,
                                                lane_bytes=4, base=self.base_der,
                                                slot_bytes=self.slot_der, **common)))
        if self.hist_depth:
            stores.append(("hist", AxiFrameStore(shape=self.hist_shape, depth=self.hist_depth,
                                                 lane_bytes=1, base=self.base_hist,
                                                 slot_bytes=self.slot_hist, **common)))
        readers = self.raw_depth + self.der_depth + self.hist_depth
        m.submodules.arbiter = arb = AXI4Arbiter(
            readers=readers, writers=len(stores),
            addr_width=self.addr_width, data_width=self.data_width, id_width=self.id_width)
        wiring.connect(m, arb.axi, wiring.flipped(self.axi))
        # Every read channel's prefetch FIFO, in one memory written from R by RID.
        # Its channels by falling rate (its fixed priorities): the derivative
        # channels (4 bytes per pixel) first, then the others (1 byte) in ARID order.
        m.submodules.prefetch = buf = SharedFIFOs(
            channels=readers, width=self.data_width,
            fifo_beats=self.prefetch_bursts * self.burst_beats)
        R, D = self.raw_depth, self.der_depth

        def channel_of(read_id):
            if R <= read_id < R + D:
                return read_id - R
            return read_id + D if read_id < R else read_id

        m.d.comb += [
            buf.w.valid.eq(arb.r.valid),
            buf.w.payload.data.eq(arb.r.payload.data),
            buf.clear.eq(self.clear),
        ]
        with m.Switch(arb.r.payload.channel):
            for k in range(readers):
                with m.Case(k):
                    m.d.comb += buf.w.payload.channel.eq(channel_of(k))

        # Every store's write buffer, in one memory, filled through a fixed-priority
        # front (one store per clock) in the same order by rate: der, raw, hist; two
        # staged beats per store let W carry two beats in three clocks.
        names = [name for name, _ in stores]
        order = ([names.index("der")] if "der" in names else []) + \
            [i for i, n in enumerate(names) if n != "der"]
        beat_bits = self.data_width + self.data_width // 8
        m.submodules.write_front = front = SharedWriteFront(channels=len(stores),
                                                            width=beat_bits)
        m.submodules.write_buffer = wbuf = SharedFIFOs(
            channels=len(stores), width=beat_bits,
            fifo_beats=self.write_bursts * self.burst_beats, stages=2)
        wiring.connect(m, front.o, wbuf.w)
        m.d.comb += [front.room.eq(wbuf.room), wbuf.clear.eq(self.clear)]
        for w_id, (_, st) in enumerate(stores):
            c = order.index(w_id)
            wiring.connect(m, st.wq, front.i[c])
            wiring.connect(m, wbuf.o[c], st.wbeats)
            m.d.comb += st.wq_room.eq(wbuf.room[c])

        # Frame size in pixels, registered (one multiplier, off the pixel path).
        npix = Signal(range(max_pixels + 1))
        m.d.sync += npix.eq(self.width * self.height)

        rid = 0
        for w_id, (name, st) in enumerate(stores):
            m.submodules[name] = st
            wiring.connect(m, wiring.flipped(getattr(self, f"{name}_i")), st.i)
            wiring.connect(m, st.o, wiring.flipped(getattr(self, f"{name}_o")))
            m.d.comb += [st.npix.eq(npix), st.base.eq(self.base), st.clear.eq(self.clear)]
            for k in range(st.depth):
                wiring.connect(m, st.ar[k], arb.ar[rid + k])
                wiring.connect(m, buf.o[channel_of(rid + k)], st.beats[k])
                m.d.comb += self.underrun[rid + k].eq(st.underrun[k])
            rid += st.depth
            wiring.connect(m, st.aw, arb.aw[w_id])
            wiring.connect(m, st.w, arb.w[w_id])
            m.d.comb += [st.b.eq(arb.b[w_id]),
                         getattr(self, f"{name}_frames").eq(st.frames),
                         self.write_stall[w_id].eq(st.write_stall),
                         self.sync_error[w_id].eq(st.sync_error)]
        m.d.comb += [arb.clear.eq(self.clear),
                     self.axi_error.eq(arb.error | buf.overflow | wbuf.overflow)]
        return m
