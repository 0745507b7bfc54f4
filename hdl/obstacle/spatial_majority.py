"""Spatial majority of a binary image: ``>= need`` of the ``rows x cols`` neighbourhood."""

from amaranth.hdl import Module, Mux
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.stream.chain import connect_chain
from ridgeflow.hdl.stream.line_buffer import check_dimension
from ridgeflow.hdl.stream.pixel import pixel_signature
from ridgeflow.hdl.stream.pixel_map import PixelMap
from ridgeflow.hdl.stream.window import MAX_TAPS, HorizontalWindow, VerticalWindow

__all__ = ["SpatialMajority", "majority_layout"]


#: Most values one pipeline stage of the maps adds.
GROUP = 8


def _tree_sum(values):
    """The sum of ``values`` as a balanced tree of additions in one combinational
    expression (Yosys may map it to a carry-save tree in LUTs).  Not
    :func:`~ridgeflow.hdl.arith.adder_tree.pipelined_sum`, which registers every
    addition: flip-flops are the sensor's scarcest resource on the FX60, and the
    values here are a few bits wide."""
    while len(values) > 1:
        values = [values[i] + values[i + 1] if i + 1 < len(values) else values[i]
                  for i in range(0, len(values), 2)]
    return values[0]


def majority_layout():
    """A smoothed pixel: the majority bit, and ``valid``, ``row_ok``, ``floor`` passed along."""
    return data.StructLayout({"maj": 1, "valid": 1, "row_ok": 1, "floor": 1})


class SpatialMajority(wiring.Component):
    """:func:`ridgeflow.golden.obstacle.model.majority` on a stream: pixels outside the frame count as 0.

    A vertical window of ``rows`` rows, a map that sums the column's
    candidates inside the frame, a horizontal window of ``cols`` column sums
    and a map that sums those inside the frame and compares with ``need``.
    The windows replicate edges; the maps drop the replicated taps, by their
    position.  ``valid``, ``row_ok`` and ``floor`` are those of the centre pixel.

    Latency: the vertical window's ``rows // 2`` rows plus its 4
    clocks (2 for ``rows = 1``), the horizontal window's ``cols // 2 + 2``
    clocks and two maps of 3 clocks (each in two stages: the taps inside the
    frame, then their sum; 4 clocks, three stages, for more than 8 taps: sums
    of 8 in between).  Throughput: one pixel per clock, any gaps and
    back-pressure (every part is a stream block); at a frame's end the
    vertical window flushes ``rows // 2`` rows, so a source with less
    vertical blanking than that waits.  Memory: one line buffer of ``rows -
    1`` pixels of the input layout (4 bits) per column; registers: the
    column sums (``bits(rows)`` + 3 flag bits) of the ``cols`` window taps
    and their in-frame copies.  The design's 17 x 33 window: 64-bit line
    buffer words, a 17-input and a 33-input adder tree of 1- and 5-bit
    values.

    Parameters
    ----------
    rows : int
        Odd window height, ``1..MAX_TAPS`` (63).
    need : int
        Candidates needed, ``0..rows * cols``.
    max_width, max_height : int
    cols : int, optional
        Odd window width, ``1..MAX_TAPS``; default ``rows``.

    Members
    -------
    i : In(pixel_signature(candidate_layout()))
        (``cand``, ``valid``, ``row_ok``, ``floor``)
    o : Out(pixel_signature(majority_layout()))
    width, height : In(range(max + 1))
    """

    def __init__(self, in_layout, rows, need, max_width, max_height, cols=None):
        cols = rows if cols is None else cols
        for name, v in (("rows", rows), ("columns", cols)):
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_TAPS \
                    or v % 2 != 1:
                raise ValueError(f"majority {name} must be an odd integer in 1..{MAX_TAPS}, "
                                 f"not {v!r}")
        if isinstance(need, bool) or not isinstance(need, int) or not 0 <= need <= rows * cols:
            raise ValueError(f"majority need must be in 0..{rows * cols}, not {need!r}")
        check_dimension("max_width", max_width)
        check_dimension("max_height", max_height)
        self.in_layout, self.rows, self.cols, self.need = in_layout, rows, cols, need
        self.max_width, self.max_height = max_width, max_height
        super().__init__({
            "i": In(pixel_signature(in_layout)),
            "o": Out(pixel_signature(majority_layout())),
            "width": In(range(max_width + 1)),
            "height": In(range(max_height + 1)),
        })

    def elaborate(self, platform):
        m = Module()
        K, r = self.rows, self.rows // 2          # vertical
        L, q = self.cols, self.cols // 2          # horizontal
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

        def centre(window, c):
            return {"valid": window[c].valid, "row_ok": window[c].row_ok,
                    "floor": window[c].floor}

        # Each map in two stages: the taps inside the frame (the position compares),
        # registered; then their sum (and the comparison with need).  More than
        # GROUP taps: a stage between them sums groups of GROUP, so no stage adds
        # more than GROUP values (the 33 column sums of the design's window: 5
        # partial sums, then their total).
        def partial_sums(d):
            taps = list(d["taps"])
            return {"taps": [_tree_sum(taps[k:k + GROUP]) for k in range(0, len(taps), GROUP)],
                    "valid": d["valid"], "row_ok": d["row_ok"], "floor": d["floor"]}

        def stages(first, last, n):
            return [first, partial_sums, last] if n > GROUP else [first, last]

        def column_taps(window, pos):
            return {"taps": [window[k].cand & inside(pos.y, k - r, pos.height)
                             for k in range(K)], **centre(window, r)}

        def column_sum(d):
            count = _tree_sum(list(d["taps"]))
            return {"count": count, "valid": d["valid"], "row_ok": d["row_ok"],
                    "floor": d["floor"]}

        def threshold_taps(window, pos):
            return {"taps": [Mux(inside(pos.x, k - q, pos.width), window[k].count, 0)
                             for k in range(L)], **centre(window, q)}

        def threshold(d):
            total = _tree_sum(list(d["taps"]))
            return {"maj": total >= self.need, "valid": d["valid"], "row_ok": d["row_ok"],
                    "floor": d["floor"]}

        connect_chain(m, self, [
            ("vwin", VerticalWindow(self.in_layout, K, W, H)),
            ("colsum", PixelMap(data.ArrayLayout(self.in_layout, K), col_layout,
                                stages(column_taps, column_sum, K),
                                position=True, max_width=W, max_height=H)),
            ("hwin", HorizontalWindow(col_layout, L, W)),
            ("rowsum", PixelMap(data.ArrayLayout(col_layout, L), majority_layout(),
                                stages(threshold_taps, threshold, L),
                                position=True, max_width=W, max_height=H)),
        ])
        return m
