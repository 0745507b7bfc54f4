"""Connect stream blocks in a row, sharing the run-time frame geometry."""

from amaranth.hdl import Cat
from amaranth.lib import wiring

__all__ = ["connect_chain"]


def connect_chain(m, owner, blocks):
    """Add ``blocks`` (``(name, block)`` pairs) to ``m`` as submodules, connected
    ``owner.i -> block.i, block.o -> next.i, ..., last.o -> owner.o``; every
    block's ``width``/``height`` is driven from ``owner``'s.  Returns the
    ``error`` outputs of the blocks that have one, OR-ed into one value
    (``None`` if none has)."""
    prev = wiring.flipped(owner.i)
    errors = []
    for name, block in blocks:
        m.submodules[name] = block
        wiring.connect(m, prev, block.i)
        prev = block.o
        for port in ("width", "height"):
            if hasattr(block, port):
                m.d.comb += getattr(block, port).eq(getattr(owner, port))
        if hasattr(block, "error"):
            errors.append(block.error)
    wiring.connect(m, prev, wiring.flipped(owner.o))
    return Cat(*errors).any() if errors else None
