"""The prefetch FIFOs of many read channels in one block-RAM array.

An AXI4 read data channel delivers at most one beat per clock, to one reader
(by ``RID``).  Separate FIFOs per reader each need the full bus width in
block RAM whatever their depth: at 256 bits a 64-beat FIFO takes 8 RAMB16 of
which it fills one eighth, so eight readers took 64.  :class:`SharedReadBuffer`
keeps all of them in one memory of ``channels * fifo_beats`` beats (at 256
bits and 8 x 64 beats: 8 RAMB16 in all), written by the read data channel
and read, one beat per clock, into a two-beat output stage per channel.

Behaviour
---------
``w`` carries a beat and its channel; it is stored at the tail of that
channel's region (``fifo_beats`` beats from ``channel * fifo_beats``).  Each
clock, of the channels whose region holds a beat and whose output stage has
a free place (counting a read in flight), the lowest-numbered one is chosen
and its oldest stored beat is read; the next clock it lands in the channel's
output stage.  Number the channels by falling consumption rate (fixed
priorities in rate order: the one a channel that pops every ``P`` clocks
needs is met when the faster channels leave the port free often enough; in
the frame stores the derivative channels, a beat every 8 pixels at 256 bits,
come before the raw ones, every 32).
``o[c]`` offers the oldest staged beat of channel ``c``; the stage holds two,
so a channel can pop a beat every clock while the read port serves others.
Every channel's beats come out in the order they came in, whatever the
interleaving of the channels on ``w``.

The buffer never holds ``w`` (no ``ready``): the readers request a burst only
when they have room for it (:class:`~hdl.burst_reader.BurstReader`, credits
of ``fifo_beats`` beats per channel, counting the beats in the output
stage).  A beat for a channel whose region is full is dropped and sets the
sticky ``overflow`` (a memory or routing fault; it cannot happen with
correct credits).

Latency: a beat on ``w`` is on ``o`` 3 clocks later at the earliest (stored,
read, staged).  Throughput: one beat per clock in (any channel), one beat
per clock out of the memory in all; each channel's ``o`` can deliver two
beats in a row, and alone up to two beats in three clocks (a refill is
issued once a place is free, not on the pop itself, which keeps the
consumer's ``ready`` out of the read address path), shared with the others
as often as the read port serves it.  For the frame stores the demand is below that: a channel of
``c`` bytes per pixel pops a beat every ``data_width / 8 / c`` pixels, all
channels together at most one beat per clock (the bus bound; 0.75 for
``paper`` at 128 bits, 0.625 for ``improved`` at 256).

Resources: one simple dual-port memory of ``channels * fifo_beats`` words of
``data_width`` bits (block RAM: ``data_width / 36`` RAMB16 per 512 words on
Virtex-4, e.g. 8 RAMB16 for 8 x 64 beats of 256 bits; 4 for 6 x 64 of 128
bits), two ``data_width``-bit registers per channel for the output stage,
and per channel two pointers and two counters.
"""

from amaranth.hdl import Cat, Module, Mux, Signal, unsigned
from amaranth.lib import data, stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

__all__ = ["SharedReadBuffer", "tagged_beat_layout"]


def tagged_beat_layout(channels, data_width):
    """A read data beat and the channel it belongs to."""
    return data.StructLayout({"channel": range(channels), "data": unsigned(data_width)})


class SharedReadBuffer(wiring.Component):
    """FIFOs of ``channels`` read channels in one memory, with a two-beat output stage each.

    Parameters
    ----------
    channels : int
        Read channels, >= 1.
    data_width : int
        Bits per beat, >= 1.
    fifo_beats : int
        Beats per channel's region, >= 1.

    Members
    -------
    w : In(stream.Signature(tagged_beat_layout(channels, data_width), always_ready=True))
        Read data beats with their channel (from ``RID``).
    o : Out(stream.Signature(unsigned(data_width))).array(channels)
        Each channel's beats, in order.
    overflow : Out(1)
        Sticky: a beat arrived for a full region; cleared by ``clear``.
    clear : In(1)
    """

    def __init__(self, *, channels, data_width, fifo_beats):
        if not isinstance(channels, int) or isinstance(channels, bool) or channels < 1:
            raise ValueError(f"channels must be a positive integer, not {channels!r}")
        if not isinstance(data_width, int) or isinstance(data_width, bool) or data_width < 1:
            raise ValueError(f"data_width must be a positive integer, not {data_width!r}")
        if not isinstance(fifo_beats, int) or isinstance(fifo_beats, bool) or fifo_beats < 1:
            raise ValueError(f"fifo_beats must be a positive integer, not {fifo_beats!r}")
        self.channels, self.data_width, self.fifo_beats = channels, data_width, fifo_beats
        super().__init__({
            "w": In(stream.Signature(tagged_beat_layout(channels, data_width),
                                     always_ready=True)),
            "o": Out(stream.Signature(unsigned(data_width))).array(channels),
            "overflow": Out(1),
            "clear": In(1),
        })

    @property
    def depth(self):
        """Words of the memory."""
        return self.channels * self.fifo_beats

    def elaborate(self, platform):
        m = Module()
        C, F, D = self.channels, self.fifo_beats, self.data_width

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

        # Write side.
        ch = self.w.payload.channel
        incoming = [Signal(name=f"incoming{c}") for c in range(C)]
        for c in range(C):
            m.d.comb += incoming[c].eq(self.w.valid & (ch == c) & (stored[c] != F))
        m.d.comb += [wr.data.eq(self.w.payload.data), wr.en.eq(Cat(*incoming).any())]
        with m.Switch(ch):
            for c in range(C):
                with m.Case(c):
                    m.d.comb += wr.addr.eq(address(c, wptr[c]))
        with m.If(self.clear):
            m.d.sync += self.overflow.eq(0)
        with m.Elif(self.w.valid & ~Cat(*incoming).any()):
            m.d.sync += self.overflow.eq(1)

        # Output stages: two registers per channel, `head` the older one.
        buf = [[Signal(D, name=f"stage{c}_{j}") for j in range(2)] for c in range(C)]
        full = [Signal(2, name=f"full{c}") for c in range(C)]
        head = [Signal(name=f"head{c}") for c in range(C)]
        pop = [Signal(name=f"pop{c}") for c in range(C)]
        for c in range(C):
            m.d.comb += [
                self.o[c].valid.eq(full[c].bit_select(head[c], 1)),
                self.o[c].payload.eq(Mux(head[c], buf[c][1], buf[c][0])),
                pop[c].eq(self.o[c].valid & self.o[c].ready),
            ]

        # Read side: one read per clock, for the lowest-numbered channel that
        # has a stored beat and a free place in its stage (a read in flight
        # counts as taken).
        flight = Signal()                   # a read issued last clock ...
        flight_ch = Signal(range(C))        # ... for this channel
        want = []
        for c in range(C):
            in_flight = flight & (flight_ch == c)
            occupied = full[c][0] + full[c][1] + in_flight
            w_ = Signal(name=f"want{c}")
            m.d.comb += w_.eq((stored[c] != 0) & (occupied < 2))
            want.append(w_)
        grant = Signal(range(C))
        any_ = Signal()
        m.d.comb += any_.eq(Cat(*want).any())
        for c in reversed(range(C)):
            with m.If(want[c]):
                m.d.comb += grant.eq(c)
        reading = [Signal(name=f"reading{c}") for c in range(C)]
        for c in range(C):
            m.d.comb += reading[c].eq(any_ & (grant == c))
        with m.Switch(grant):
            for c in range(C):
                with m.Case(c):
                    m.d.comb += rd.addr.eq(address(c, rptr[c]))
        m.d.comb += rd.en.eq(any_)
        m.d.sync += [flight.eq(any_), flight_ch.eq(grant)]

        for c in range(C):
            with m.If(incoming[c]):
                m.d.sync += wptr[c].eq(advance(wptr[c]))
            with m.If(reading[c]):
                m.d.sync += rptr[c].eq(advance(rptr[c]))
            m.d.sync += stored[c].eq(stored[c] + incoming[c] - reading[c])

            # The beat read last clock lands in the free place: the head if the
            # stage is empty, else the other one (a stage with only its second
            # place full does not occur).
            landing = flight & (flight_ch == c)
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
