"""A two-entry register slice for streams."""

from amaranth.hdl import Module, Shape, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

__all__ = ["SkidBuffer"]


class SkidBuffer(wiring.Component):
    """Two-entry skid buffer (pipeline register slice) for any stream payload.

    It cuts every combinational path through a stream: ``o.valid`` and
    ``o.payload`` come from a register, and so does ``i.ready`` (it is low
    only while the spare entry is occupied).  Insert one between blocks to
    stop a ``ready`` chain from growing through a pipeline; every block in
    :mod:`hdl` already has one on its input.

    Latency: 1 clock (a payload accepted on ``i`` is offered on ``o`` in the
    next cycle).  Throughput: one transfer per clock, sustained, under any
    pattern of input gaps and output back-pressure; the payload order is
    preserved and no payload is lost or duplicated.

    Resources: two payload-wide registers, two flags.  The spare entry's enable
    is ``~spare_valid`` alone (it loads the input on every clock while it is
    empty), so ``o.ready`` drives only the output register's enable and the
    flags.

    Parameters
    ----------
    layout : shape-like
        Shape of the payload (any shape, usually a
        :func:`~ridgeflow.hdl.stream.pixel.pixel_layout`).

    Members
    -------
    i : ``In(stream.Signature(layout))``
        Input stream.
    o : ``Out(stream.Signature(layout))``
        Output stream.
    """

    def __init__(self, layout):
        try:
            Shape.cast(layout)
        except TypeError as e:
            raise TypeError(f"Skid buffer layout must be a shape-like object, not {layout!r}") from e
        self._layout = layout
        super().__init__({
            "i": In(stream.Signature(layout)),
            "o": Out(stream.Signature(layout)),
        })

    @property
    def layout(self):
        return self._layout

    def elaborate(self, platform):
        m = Module()

        spare = Signal(self._layout)
        spare_valid = Signal()

        m.d.comb += self.i.ready.eq(~spare_valid)

        with m.If(~self.o.valid | self.o.ready):
            # The output register is free (empty, or emptied this cycle).
            with m.If(spare_valid):
                m.d.sync += [
                    self.o.payload.eq(spare),
                    self.o.valid.eq(1),
                    spare_valid.eq(0),
                ]
            with m.Else():
                m.d.sync += [
                    self.o.payload.eq(self.i.payload),
                    self.o.valid.eq(self.i.valid),
                ]
        with m.Elif(self.i.valid & ~spare_valid):
            # The output is held: park the incoming payload in the spare entry.
            m.d.sync += spare_valid.eq(1)
        # The spare entry takes the input on every clock while it is empty (its word is
        # not used then): the same word as loading it only when parked, but its enable
        # is a register's, not behind o.ready and the owner's clock enable (whose net
        # reaches every register of the owner: on ECP5 that path ended at the spare
        # entry's enables, the flow core's slowest).
        with m.If(~spare_valid):
            m.d.sync += spare.eq(self.i.payload)

        return m
