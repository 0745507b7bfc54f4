"""The obstacle pipeline as a stage top: one stream in, one stream out, for the simulators."""

from amaranth.hdl import Module, signed
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.hdl.obstacle.pipeline import ObstaclePipeline
from ridgeflow.hdl.obstacle.gate import obstacle_input_layout
from ridgeflow.hdl.stream.pixel import pixel_signature

__all__ = ["ObstacleTop", "obstacle_output_layout"]


def obstacle_output_layout(k_bits):
    """The stage top's output pixel: the mask pixel and the latest frame estimates
    (``rho``, ``speed_k`` and their known flags) as they are when it leaves."""
    return data.StructLayout({
        "obstacle": 1, "valid": 1, "rho_known": 1, "speed_known": 1,
        "rho": signed(24), "speed_k": signed(k_bits),
    })


class ObstacleTop(wiring.Component):
    """:class:`~ridgeflow.hdl.obstacle.pipeline.ObstaclePipeline` with its estimates beside each output pixel.

    The estimates of frame ``n`` are final before the last pixel of its mask
    leaves (the row solver finishes a frame while its last rows still pass
    the spatial majority), and the next frame's cannot come before it (the
    input side runs at most the pixel FIFO, two rows, ahead of the output):
    so the last pixel of each output frame carries that frame's estimates.
    Same parameters, latency and throughput as the pipeline.  With
    ``history="external"`` the temporal vote's history is outside, behind the
    pipeline's ``hist_o`` / ``hist_i`` streams, which the top passes through
    (for synthesis and place and route of the pipeline as the sensor holds it;
    the simulators run the on-chip history).

    Members
    -------
    i : In(pixel_signature(obstacle_input_layout()))
    o : Out(pixel_signature(obstacle_output_layout(k_bits)))
    error : Out(1)
    hist_o, hist_i : with ``history="external"``, as
        :class:`~ridgeflow.hdl.obstacle.pipeline.ObstaclePipeline`'s.
    """

    def __init__(self, camera, width, height, params=None, history="onchip"):
        self.pipeline = ObstaclePipeline(camera, width, height, params, history=history)
        self.k_bits = self.pipeline.widths["K"]
        members = {
            "i": In(pixel_signature(obstacle_input_layout())),
            "o": Out(pixel_signature(obstacle_output_layout(self.k_bits))),
            "error": Out(1),
        }
        if history == "external":
            members["hist_o"] = self.pipeline.signature.members["hist_o"]
            members["hist_i"] = self.pipeline.signature.members["hist_i"]
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        m.submodules.pipeline = p = self.pipeline
        wiring.connect(m, wiring.flipped(self.i), p.i)
        if p.history == "external":
            wiring.connect(m, p.hist_o, wiring.flipped(self.hist_o))
            wiring.connect(m, wiring.flipped(self.hist_i), p.hist_i)
        d = self.o.payload.data
        m.d.comb += [
            self.o.valid.eq(p.o.valid), p.o.ready.eq(self.o.ready),
            self.o.payload.sof.eq(p.o.payload.sof), self.o.payload.eol.eq(p.o.payload.eol),
            d.obstacle.eq(p.o.payload.data.obstacle), d.valid.eq(p.o.payload.data.valid),
            d.rho_known.eq(p.rho_known), d.speed_known.eq(p.speed_known),
            d.rho.eq(p.rho), d.speed_k.eq(p.speed_k), self.error.eq(p.error),
        ]
        return m
