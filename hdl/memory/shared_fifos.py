"""Many FIFOs in one block-RAM array: the frame stores' read and write buffers.

Block RAM is allocated by width: a FIFO of 64 beats of 256 bits takes 8
RAMB16 on Virtex-4 (512 x 36 each) of which it fills one eighth, so eight
read channels would take 64 and three write buffers 24.  :class:`SharedFIFOs`
keeps the FIFOs of many channels in one memory of ``channels * fifo_beats``
words (8 RAMB16 for up to 512 words of 256 bits), written one word per clock
by one source (the AXI read data channel, by ``RID``; or the write side's
arbiter, :class:`SharedWriteFront`) and read one word per clock into a small
output stage of registers per channel.

Behaviour
---------
``w`` carries a word and its channel; it is stored at the tail of that
channel's region (``fifo_beats`` words from ``channel * fifo_beats``).  Each
clock, of the channels whose region holds a word and whose output stage has
a free place (counting a read in flight), the lowest-numbered one is chosen
and its oldest stored word is read; the next clock it lands in the channel's
output stage.  Number the channels by falling consumption rate (fixed
priorities in rate order: a channel that pops every ``P`` clocks is served
in time when the faster channels leave the port free often enough; in the
frame stores the derivative channels, a beat every 8 pixels at 256 bits,
come before the raw ones, every 32).  ``o[c]`` offers the oldest staged word
of channel ``c``.  Every channel's words come out in the order they came in,
whatever the interleaving of the channels on ``w``.

``w`` is never held (no ``ready``): the source must know there is room.  The
read channels have credits (:class:`~ridgeflow.hdl.memory.burst_reader.BurstReader`:
``fifo_beats`` per channel, counting the staged beats); the write front
looks at ``room``.  A word for a full region is dropped and sets the sticky
``overflow`` (a memory or routing fault; it cannot happen with correct
credits).

Stages: ``stages = 2`` (the read buffer): a channel can pop two words in a
row, and alone two in three clocks (a refill is issued once a place is
free, not on the pop itself, which keeps the consumer's ``ready`` out of the
read address path), shared with the others as often as the read port serves
it; lockstep consumers (a store's channels all pop in the same clock) are
refilled one after the other while they use their second word.  ``stages =
1``: one word every two clocks per channel (for consumers that slow; the
frame stores' write buffers use 2: with one stage, W carried 0.5 beats per
clock and the sensor ran at 0.904 pixels per clock at 128 bits).

Latency: a word on ``w`` is on ``o`` 3 clocks later at the earliest (stored,
read, staged).  Throughput: one word per clock in (any channel), one per
clock out of the memory in all.

Resources: one simple dual-port memory of ``channels * fifo_beats`` words of
``width`` bits (block RAM: ``ceil(width / 36)`` RAMB16 per 512 words on
Virtex-4, e.g. 8 for 8 x 64 beats of 256 bits; 4 for 6 x 64 of 128 bits),
``stages`` ``width``-bit registers per channel, and per channel two pointers
and a counter, with its "not full" (``room``) and "not empty" as flags
updated beside it, so the read choice and ``room`` start at flip-flops.
"""

from amaranth.hdl import Cat, Module, Mux, Signal, unsigned
from amaranth.lib import data, stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

__all__ = ["SharedFIFOs", "SharedWriteFront", "tagged_layout"]


def tagged_layout(channels, width):
    """A word and the channel it belongs to."""
    return data.StructLayout({"channel": range(channels), "data": unsigned(width)})


def _check_positive(name, value):
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ValueError(f"{name} must be a positive integer, not {value!r}")


class SharedFIFOs(wiring.Component):
    """FIFOs of ``channels`` channels in one memory, with an output stage of registers each.

    Parameters
    ----------
    channels : int
        Channels, >= 1.
    width : int
        Bits per word, >= 1.
    fifo_beats : int
        Words per channel's region, >= 1.
    stages : int
        Output registers per channel, 1 or 2.

    Members
    -------
    w : In(stream.Signature(tagged_layout(channels, width), always_ready=True))
        Words with their channel.
    o : Out(stream.Signature(unsigned(width))).array(channels)
        Each channel's words, in order.
    room : Out(channels)
        Bit ``c``: channel ``c``'s region is not full (a word for it may come).
    overflow : Out(1)
        Sticky: a word arrived for a full region; cleared by ``clear``.
    clear : In(1)
    """

    def __init__(self, *, channels, width, fifo_beats, stages=2):
        _check_positive("channels", channels)
        _check_positive("width", width)
        _check_positive("fifo_beats", fifo_beats)
        if stages not in (1, 2):
            raise ValueError(f"stages must be 1 or 2, not {stages!r}")
        self.channels, self.width, self.fifo_beats = channels, width, fifo_beats
        self.stages = stages
        super().__init__({
            "w": In(stream.Signature(tagged_layout(channels, width), always_ready=True)),
            "o": Out(stream.Signature(unsigned(width))).array(channels),
            "room": Out(channels),
            "overflow": Out(1),
            "clear": In(1),
        })

    @property
    def depth(self):
        """Words of the memory."""
        return self.channels * self.fifo_beats

    def elaborate(self, platform):
        m = Module()
        C, F, D, S = self.channels, self.fifo_beats, self.width, self.stages

        m.submodules.mem = mem = Memory(shape=unsigned(D), depth=C * F, init=[])
        wr = mem.write_port()
        rd = mem.read_port(transparent_for=())

        def address(c, pointer):        # channel c's region starts at c * F
            return pointer + c * F if c else pointer

        def advance(pointer):
            return Mux(pointer == F - 1, 0, pointer + 1)

        wptr = [Signal(range(F), name=f"wptr{c}") for c in range(C)]
        rptr = [Signal(range(F), name=f"rptr{c}") for c in range(C)]
        stored = [Signal(range(F + 1), name=f"stored{c}") for c in range(C)]
        # stored != F and stored != 0 as flags, updated with `stored` (from
        # its old value, not through its adder).
        room = [Signal(init=1, name=f"room{c}") for c in range(C)]
        nonempty = [Signal(name=f"nonempty{c}") for c in range(C)]
        for c in range(C):
            m.d.comb += self.room[c].eq(room[c])

        # Write side.
        ch = self.w.payload.channel
        incoming = [Signal(name=f"incoming{c}") for c in range(C)]
        for c in range(C):
            m.d.comb += incoming[c].eq(self.w.valid & (ch == c) & room[c])
        m.d.comb += [wr.data.eq(self.w.payload.data), wr.en.eq(Cat(*incoming).any())]
        with m.Switch(ch):
            for c in range(C):
                with m.Case(c):
                    m.d.comb += wr.addr.eq(address(c, wptr[c]))
        with m.If(self.clear):
            m.d.sync += self.overflow.eq(0)
        with m.Elif(self.w.valid & ~Cat(*incoming).any()):
            m.d.sync += self.overflow.eq(1)

        # Output stages: S registers per channel, `head` the oldest.
        buf = [[Signal(D, name=f"stage{c}_{j}") for j in range(S)] for c in range(C)]
        full = [Signal(S, name=f"full{c}") for c in range(C)]
        head = [Signal(name=f"head{c}") for c in range(C)] if S == 2 else None
        pop = [Signal(name=f"pop{c}") for c in range(C)]
        for c in range(C):
            if S == 2:
                m.d.comb += [
                    self.o[c].valid.eq(full[c].bit_select(head[c], 1)),
                    self.o[c].payload.eq(Mux(head[c], buf[c][1], buf[c][0])),
                ]
            else:
                m.d.comb += [self.o[c].valid.eq(full[c][0]), self.o[c].payload.eq(buf[c][0])]
            m.d.comb += pop[c].eq(self.o[c].valid & self.o[c].ready)

        # Read side: one read per clock, for the lowest-numbered channel that
        # has a stored word and a free place in its stage (a read in flight
        # counts as taken).  The choice is one-hot (`sel`), straight into an
        # AND-OR of the read addresses.
        flight = Signal(C)                  # bit c: a read for channel c issued last clock
        want = []
        for c in range(C):
            occupied = sum(full[c][j] for j in range(S)) + flight[c]
            w_ = Signal(name=f"want{c}")
            m.d.comb += w_.eq(nonempty[c] & (occupied < S))
            want.append(w_)
        sel = []
        for c in range(C):
            s_ = Signal(name=f"sel{c}")
            m.d.comb += s_.eq(want[c] & ~Cat(*want[:c]).any() if c else want[0])
            sel.append(s_)
        addr = 0
        for c in range(C):
            addr = addr | Mux(sel[c], address(c, rptr[c]), 0)
        m.d.comb += [rd.addr.eq(addr), rd.en.eq(Cat(*want).any())]
        m.d.sync += flight.eq(Cat(*sel))

        for c in range(C):
            reading = sel[c]
            with m.If(incoming[c]):
                m.d.sync += wptr[c].eq(advance(wptr[c]))
            with m.If(reading):
                m.d.sync += rptr[c].eq(advance(rptr[c]))
            m.d.sync += stored[c].eq(stored[c] + incoming[c] - reading)
            with m.If(incoming[c] & ~reading):
                m.d.sync += [room[c].eq(stored[c] != F - 1), nonempty[c].eq(1)]
            with m.Elif(reading & ~incoming[c]):
                m.d.sync += [room[c].eq(1), nonempty[c].eq(stored[c] != 1)]

            landing = flight[c]
            if S == 1:
                with m.If(landing):
                    m.d.sync += [buf[c][0].eq(rd.data), full[c].eq(1)]
                with m.Elif(pop[c]):
                    m.d.sync += full[c].eq(0)
                continue
            # The word read last clock lands in the free place: the head if the
            # stage is empty, else the other one (a stage with only its second
            # place full does not occur).
            head_full = full[c].bit_select(head[c], 1)
            slot = Signal(name=f"slot{c}")
            m.d.comb += slot.eq(Mux(head_full, ~head[c], head[c]))
            with m.If(landing):
                with m.If(slot):
                    m.d.sync += buf[c][1].eq(rd.data)
                with m.Else():
                    m.d.sync += buf[c][0].eq(rd.data)
            set_bits = Mux(landing, Mux(slot, 0b10, 0b01), 0)
            clear_bits = Mux(pop[c], Mux(head[c], 0b10, 0b01), 0)
            m.d.sync += full[c].eq((full[c] & ~clear_bits) | set_bits)
            with m.If(pop[c]):
                m.d.sync += head[c].eq(~head[c])
        return m


class SharedWriteFront(wiring.Component):
    """Several word streams into one :class:`SharedFIFOs` input, fixed priority.

    Each clock the lowest-numbered input with a word and room in its region
    (``room``, from the FIFOs) passes its word, tagged with its number, to
    ``o``; the others wait (``ready`` low).  Purely combinational.

    Parameters
    ----------
    channels, width : int

    Members
    -------
    i : In(stream.Signature(unsigned(width))).array(channels)
    room : In(channels)
    o : Out(stream.Signature(tagged_layout(channels, width), always_ready=True))
    """

    def __init__(self, *, channels, width):
        _check_positive("channels", channels)
        _check_positive("width", width)
        self.channels, self.width = channels, width
        super().__init__({
            "i": In(stream.Signature(unsigned(width))).array(channels),
            "room": In(channels),
            "o": Out(stream.Signature(tagged_layout(channels, width), always_ready=True)),
        })

    def elaborate(self, platform):
        m = Module()
        C = self.channels
        ok = [self.i[c].valid & self.room[c] for c in range(C)]
        with m.If(Cat(*ok).any()):
            m.d.comb += self.o.valid.eq(1)
            for c in reversed(range(C)):
                with m.If(ok[c]):
                    m.d.comb += [self.o.payload.channel.eq(c),
                                 self.o.payload.data.eq(self.i[c].payload)]
        for c in range(C):
            m.d.comb += self.i[c].ready.eq(ok[c] & ~Cat(*ok[:c]).any() if c else ok[c])
        return m
