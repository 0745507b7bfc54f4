"""One-row delay line on block RAM."""

from amaranth.hdl import Cat, Module, Shape, Signal, Value
from amaranth.lib import wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

__all__ = ["LineBuffer", "MAX_WIDTH_LIMIT", "slice_bits"]

#: Largest ``max_width`` accepted by the blocks in :mod:`hdl`.
MAX_WIDTH_LIMIT = 4096


def check_dimension(name, value, *, minimum=1, limit=MAX_WIDTH_LIMIT):
    """Validate an elaboration-time frame dimension (shared by the stream blocks)."""
    if not isinstance(value, int) or isinstance(value, bool):
        raise TypeError(f"{name} must be an integer, not {value!r}")
    if not minimum <= value <= limit:
        raise ValueError(f"{name} must be between {minimum} and {limit}, not {value}")


class LineBuffer(wiring.Component):
    """One-row delay: returns, for column ``addr``, the value written there one row ago.

    This is a pipeline *primitive*, not a stream block: it has no handshake of
    its own and lives inside the clock-enable pipeline of the block that uses
    it (:class:`~ridgeflow.hdl.stream.window.VerticalWindow` keeps its ``taps - 1`` rows in
    one, as an array of pixels per word).  On
    every clock with ``en`` high it reads the word stored at ``addr`` into
    ``r_data`` and, if ``w_en`` is high (the default when it is not driven),
    writes ``w_data`` to the same address; with ``w_en`` low the word is kept,
    so that it is read again one row later.  The read port is
    synchronous and **not** transparent (``transparent_for=()``), so the
    read returns the *old* word: with the enclosing block sweeping ``addr``
    over ``0 .. width-1`` once per row (its column counter), ``r_data`` is the
    value the same column had one row earlier, for any ``width`` from 1 to
    ``max_width``.  Non-transparent ports also infer cleanly in Vivado and ISE.

    With ``separate_w_addr=True`` the write goes to its own address input,
    ``w_addr``, instead of ``addr`` (still on a clock with ``en`` and ``w_en``
    high).  :class:`~ridgeflow.hdl.stream.window.VerticalWindow` uses it to write a column's
    word back one clock late, at the previous clock's column, shifted by one
    row (its ``r_data`` with the new pixel in front).  A read of an
    address written on the same clock returns the old word; a read on a later
    clock returns the new one.

    With ``collision_free=True`` (only with ``separate_w_addr``) the enclosing
    block declares that it never uses the word of a read at the address
    written on the same clock: the memories get Yosys' ``no_rw_check``
    attribute, and such a read returns an undefined word in synthesised
    hardware (simulation still returns the old one).  Without it, Yosys keeps
    the old-word behaviour by emulation, as block RAMs leave a read-write
    collision between their two ports undefined: on ECP5 (``synth_ecp5``
    0.71) every write goes through registers one clock late (address, data,
    enable) and a bypass multiplexer, with a register of the late write's
    data, sits behind the RAM's output: a LUT between the RAM's 4.3 ns
    clock-to-out and the next register, and about two registers per bit.

    With ``read_latency=2`` the word read is registered a second time, on the
    next clock with ``en`` high, with nothing between the block RAM's output
    and that register: the RAM's output register where the synthesiser maps
    it into the block RAM (Vivado: ``DOB_REG``), else a flip-flop next to it.
    Yosys' ``synth_ecp5`` (0.71) maps the DP16KD with ``REGMODE NOREG`` only,
    so on ECP5 it is a fabric flip-flop: the path out of the RAM is its
    4.3 ns clock-to-out plus one net, no logic.  A block that
    modifies the words it reads (read-modify-write, as
    :class:`~ridgeflow.hdl.stream.window.VerticalWindow`) gets a word read on
    enabled clock ``t`` on ``r_data`` after clock ``t + 1``, so writes it back
    on clock ``t + 2`` at the earliest, and may read it again from clock
    ``t + 3`` on: a loop of 3 addresses (``width >= 3``) rather than 2.

    Words are stored unchanged (any shape, no fixed-point interpretation).

    Latency: :attr:`read_latency` clocks with ``en`` high, 1 (default) or 2
    (``r_data`` is the word read at ``addr`` on the ``read_latency``-th clock
    with ``en`` high before, i.e. valid after the clock edge with ``en``
    high, and holds while ``en`` is low; a write is visible to reads on later
    clocks).  Throughput: one read and one write
    per clock.  The memory starts uninitialised (``init=[]``, zero in
    simulation); the enclosing block never uses a word before writing it in
    the current frame.

    Resources: one simple dual-port RAM of ``max_width`` words of
    ``Shape.cast(shape).width`` bits, i.e. about one 18 Kbit block RAM per
    18 Kbit of ``max_width * width`` (RAMB16 on Virtex-II Pro/Virtex-4, RAMB18
    on 7 series: 1024 x 18, 2048 x 9, 512 x 36), e.g. one per 8- or 9-bit
    line of up to 2048 pixels, two for 16-bit pixels at 1024 < width <= 2048.
    Small buffers may be mapped to distributed RAM by the synthesiser.  With
    ``read_latency=2``, ``Shape.cast(shape).width`` more flip-flops where the
    RAM's output register is not used (ECP5 with Yosys).  Words
    wider than one block RAM holds at ``max_width`` (:func:`slice_bits`: 18 bits
    up to 1024 words, 9 up to 2048) are stored in slices of that width, one
    memory each: the same number of block RAMs, none cascaded in depth, so no
    read multiplexer slows the path out of the RAM.

    Parameters
    ----------
    shape : shape-like
        Shape of a stored word (a pixel's data, possibly a struct).
    max_width : int
        Number of words (the largest row width), ``1 <= max_width <= 4096``.
    separate_w_addr : bool
        Write at ``w_addr`` rather than at ``addr`` (default ``False``: one
        address for the read and the write, and no ``w_addr`` member).
    read_latency : int
        1 (default): ``r_data`` is the RAM's read register; 2: ``r_data`` is
        that word registered once more (same enable ``en``), ``shape``-wide
        flip-flops outside the RAM where the synthesiser does not absorb them.
    collision_free : bool
        The word of a read at the address written on the same clock is not
        used (default ``False``: it is the old word); requires
        ``separate_w_addr``.

    Members
    -------
    en : ``In(1)``
        Clock enable: read (and write, see ``w_en``) this clock.
    w_en : ``In(1, init=1)``
        Write enable, qualified by ``en``; 1 unless driven.
    addr : ``In(range(max_width))``
        Column address (of the read, and of the write unless ``separate_w_addr``).
    w_addr : ``In(range(max_width))``
        Write address; only with ``separate_w_addr=True``.
    w_data : ``In(shape)``
        Word to store at ``addr`` (or ``w_addr``).
    r_data : ``Out(shape)``
        Word read from ``addr`` (registered; twice with ``read_latency=2``).
    """

    def __init__(self, shape, max_width, *, separate_w_addr=False, read_latency=1,
                 collision_free=False):
        try:
            Shape.cast(shape)
        except TypeError as e:
            raise TypeError(f"Line buffer shape must be a shape-like object, not {shape!r}") from e
        check_dimension("max_width", max_width)
        if not isinstance(separate_w_addr, bool):
            raise TypeError(f"separate_w_addr must be a bool, not {separate_w_addr!r}")
        if not isinstance(read_latency, int) or isinstance(read_latency, bool):
            raise TypeError(f"read_latency must be an integer, not {read_latency!r}")
        if read_latency not in (1, 2):
            raise ValueError(f"read_latency must be 1 or 2, not {read_latency}")
        if not isinstance(collision_free, bool):
            raise TypeError(f"collision_free must be a bool, not {collision_free!r}")
        if collision_free and not separate_w_addr:
            raise ValueError("collision_free requires separate_w_addr (with one address "
                             "every read collides with the write)")
        self._shape = shape
        self._max_width = max_width
        self._separate_w_addr = separate_w_addr
        self._read_latency = read_latency
        self._collision_free = collision_free
        members = {
            "en": In(1),
            "w_en": In(1, init=1),
            "addr": In(range(max_width)),
        }
        if separate_w_addr:
            members["w_addr"] = In(range(max_width))
        members["w_data"] = In(shape)
        members["r_data"] = Out(shape)
        super().__init__(members)

    @property
    def shape(self):
        return self._shape

    @property
    def max_width(self):
        return self._max_width

    @property
    def separate_w_addr(self):
        return self._separate_w_addr

    @property
    def read_latency(self):
        """Clocks with ``en`` high from a read at ``addr`` to its word on ``r_data`` (1 or 2)."""
        return self._read_latency

    @property
    def collision_free(self):
        return self._collision_free

    def elaborate(self, platform):
        m = Module()
        bits = Shape.cast(self._shape).width
        step = slice_bits(self._max_width)
        w_data = Value.cast(self.w_data)
        # One memory ("mem") if the word fits one block RAM's width at this depth, else
        # slices of that width ("mem0", "mem1", ...).
        bounds = [(0, bits)] if bits <= step else \
            [(lo, min(lo + step, bits)) for lo in range(0, bits, step)]
        parts = []
        for k, (lo, hi) in enumerate(bounds):
            mem = Memory(shape=hi - lo, depth=self._max_width, init=[],
                         attrs={"no_rw_check": 1} if self._collision_free else None)
            m.submodules["mem" if len(bounds) == 1 else f"mem{k}"] = mem
            rd = mem.read_port(transparent_for=())
            wr = mem.write_port()
            m.d.comb += [
                rd.en.eq(self.en),
                rd.addr.eq(self.addr),
                wr.en.eq(self.en & self.w_en),
                wr.addr.eq(self.w_addr if self._separate_w_addr else self.addr),
                wr.data.eq(w_data[lo:hi]),
            ]
            parts.append(rd.data)
        if self._read_latency == 1:
            m.d.comb += Value.cast(self.r_data).eq(Cat(*parts))
        else:
            # The second register: the RAM's data straight in, no logic (reset-less, as
            # the RAM's own read register).
            out = Signal(bits, name="r_data_reg", reset_less=True)
            with m.If(self.en):
                m.d.sync += out.eq(Cat(*parts))
            m.d.comb += Value.cast(self.r_data).eq(out)
        return m


def slice_bits(depth) -> int:
    """The widest word of one 18 Kbit block RAM ``depth`` words deep (its aspect
    ratios: 512 x 36, 1024 x 18, 2048 x 9, 4096 x 4; the same on Virtex-II Pro /
    Virtex-4 RAMB16, 7-series RAMB18 and ECP5 DP16KD).  :class:`LineBuffer` stores
    wider words in slices of this width, one memory each, so that each slice is
    one block RAM wide-and-deep enough for the whole row: no block RAMs cascaded in
    depth and no read multiplexer behind them (on ECP5 the block RAM's
    unregistered output, 4.3 ns, then goes straight into a register, with
    ``collision_free`` and ``read_latency=2``)."""
    for limit, width in ((512, 36), (1024, 18), (2048, 9), (4096, 4)):
        if depth <= limit:
            return width
    return 1
