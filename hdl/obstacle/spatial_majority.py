"""Spatial majority of a binary image: ``>= need`` of the ``size x size`` neighbourhood."""

from amaranth.hdl import Module, Mux
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.stream.chain import connect_chain
from ridgeflow.hdl.stream.line_buffer import check_dimension
from ridgeflow.hdl.stream.pixel import pixel_signature
from ridgeflow.hdl.stream.pixel_map import PixelMap
from ridgeflow.hdl.stream.window import HorizontalWindow, VerticalWindow

__all__ = ["SpatialMajority", "majority_layout"]


def majority_layout():
    """A smoothed pixel: the majority bit, and ``valid``, ``row_ok``, ``floor`` passed along."""
    return data.StructLayout({"maj": 1, "valid": 1, "row_ok": 1, "floor": 1})


class SpatialMajority(wiring.Component):
    """:func:`ridgeflow.golden.obstacle.model.majority` on a stream: pixels outside the frame count as 0.

    A vertical window of ``size`` rows, a map that sums the column's
    candidates inside the frame, a horizontal window of ``size`` column sums
    and a map that sums those inside the frame and compares with ``need``.
    The windows replicate edges; the maps drop the replicated taps, by their
    position.  ``valid``, ``row_ok`` and ``floor`` are those of the centre pixel.

    Latency: the vertical window's ``r = size // 2`` rows plus its 4
    clocks (2 for ``size = 1``), the horizontal window's ``r + 2`` clocks and
    two maps of 3 clocks (each in two stages: the taps inside the frame, then
    their sum).  Throughput: one pixel per clock, any gaps and
    back-pressure (every part is a stream block).  Memory: ``size - 1`` line
    buffers of 3 bits.

    Parameters
    ----------
    size : int
        Odd window size, 1..15.
    need : int
        Candidates needed, ``0..size**2``.
    max_width, max_height : int

    Members
    -------
    i : In(pixel_signature(candidate_layout()))
        (``cand``, ``valid``, ``row_ok``, ``floor``)
    o : Out(pixel_signature(majority_layout()))
    width, height : In(range(max + 1))
    """

    def __init__(self, in_layout, size, need, max_width, max_height):
        if not isinstance(size, int) or size < 1 or size % 2 != 1:
            raise ValueError(f"majority size must be a positive odd integer, not {size!r}")
        if not isinstance(need, int) or not 0 <= need <= size * size:
            raise ValueError(f"majority need must be in 0..{size * size}, not {need!r}")
        check_dimension("max_width", max_width)
        check_dimension("max_height", max_height)
        self.in_layout, self.size, self.need = in_layout, size, need
        self.max_width, self.max_height = max_width, max_height
        super().__init__({
            "i": In(pixel_signature(in_layout)),
            "o": Out(pixel_signature(majority_layout())),
            "width": In(range(max_width + 1)),
            "height": In(range(max_height + 1)),
        })

    def elaborate(self, platform):
        m = Module()
        K, r = self.size, self.size // 2
        W, H = self.max_width, self.max_height
        col_layout = data.StructLayout({"count": range(K + 1), "valid": 1, "row_ok": 1,
                                         "floor": 1})

        def inside(at, d, size):
            """Whether ``at + d`` is in ``[0, size)`` (``at`` already is)."""
            if d < 0:
                return at >= -d
            if d > 0:
                return at + d < size
            return 1

        def centre(window):
            return {"valid": window[r].valid, "row_ok": window[r].row_ok,
                    "floor": window[r].floor}

        # Each map in two stages: the taps inside the frame (the position compares),
        # registered; then their sum (and the comparison with need).
        def column_taps(window, pos):
            return {"taps": [window[k].cand & inside(pos.y, k - r, pos.height)
                             for k in range(K)], **centre(window)}

        def column_sum(d):
            count = 0
            for tap in d["taps"]:
                count = count + tap
            return {"count": count, "valid": d["valid"], "row_ok": d["row_ok"],
                    "floor": d["floor"]}

        def threshold_taps(window, pos):
            return {"taps": [Mux(inside(pos.x, k - r, pos.width), window[k].count, 0)
                             for k in range(K)], **centre(window)}

        def threshold(d):
            total = 0
            for tap in d["taps"]:
                total = total + tap
            return {"maj": total >= self.need, "valid": d["valid"], "row_ok": d["row_ok"],
                    "floor": d["floor"]}

        connect_chain(m, self, [
            ("vwin", VerticalWindow(self.in_layout, K, W, H)),
            ("colsum", PixelMap(data.ArrayLayout(self.in_layout, K), col_layout,
                                [column_taps, column_sum],
                                position=True, max_width=W, max_height=H)),
            ("hwin", HorizontalWindow(col_layout, K, W)),
            ("rowsum", PixelMap(data.ArrayLayout(col_layout, K), majority_layout(),
                                [threshold_taps, threshold],
                                position=True, max_width=W, max_height=H)),
        ])
        return m
