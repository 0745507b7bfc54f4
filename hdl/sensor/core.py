"""The whole sensor: camera pixels in, flow and obstacle mask out, one chip.

::

    video -> [enable] -> FrameGuard -> raw store -> Derivatives -> derivative store
          -> FlowPipeline -> FrameValidity(flow window) -> fork -> flow out
                                                           `-> obstacle pipeline
                                                               -> FrameValidity -> mask out

(with external stores, the obstacle pipeline's temporal vote keeps its
history in a third store there: ``temporal_frames - 1`` majority frames of
one byte per pixel instead of 38 RAMB16 at 640x480)

The frame stores are either :class:`~ridgeflow.hdl.memory.axi_frame_store.ExternalFrameStores`
(one AXI4 master port, frames in external memory: what a 640x480 system
needs) or the on-chip stores of :mod:`ridgeflow.hdl.flow.stage_tops` (small frames).  An
AXI4-Lite register block (:data:`REGISTERS`, described in SystemRDL in
``registers.rdl``) sets the run-time frame size, enable and the frame stores' base
address, and reports status, frame counters, the obstacle pipeline's ego-motion
estimate and the range guard: ``flow_clamped``, the pixels of the last flow frame whose
raw flow the flow core clamped (the ``clamped`` flags of the flow stream, counted as the
frame leaves the core and latched at its last pixel); the ``irq`` output (a level, from
a flip-flop) signals the events of ``irq_status`` that ``irq_enable`` selects: a flow
frame sent, a mask sent, an error flag set.

Bad input never hangs the core: the guard enforces the frame size, marks
damaged frames, and :class:`~ridgeflow.hdl.sensor.frame_validity.FrameValidity` clears the
valid flag of every output frame whose window includes one (and of the
start-up frames); the core recovers at the next start of frame.

Latency: the derivative pipeline's (2 rows + 23 clocks) and the flow pipeline's
(``paper`` 6 rows + 91 clocks, ``improved`` 13 rows + 100; their docstrings) at full
rate, plus the stores' (a few clocks).  Throughput: one pixel per clock whenever the memory
keeps up (see :mod:`ridgeflow.hdl.memory.axi_frame_store`).
"""

from amaranth.hdl import Cat, Const, Module, Mux, Signal, unsigned
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ridgeflow.golden.flow.config import FlowConfig, get_config

from ridgeflow.hdl.memory.axi_lite import AXI4LiteSignature, RegisterFile
from ridgeflow.hdl.sensor.register_map import sensor_registers
from ridgeflow.hdl.arith.fixed import saturate
from ridgeflow.hdl.flow.derivatives import Derivatives
from ridgeflow.hdl.flow.pipeline import FlowPipeline, flow_layout
from ridgeflow.hdl.sensor.frame_guard import FrameGuard
from ridgeflow.hdl.memory.frame_store import OnChipFrameStore
from ridgeflow.hdl.sensor.frame_validity import FrameValidity
from ridgeflow.hdl.stream.pixel import pixel_signature
from ridgeflow.hdl.flow.derivatives import derivative_layout

__all__ = ["Sensor", "REGISTERS", "SENSOR_ID", "STATUS_BITS", "registers", "build_sensor",
           "sensor_stores"]

def registers(max_width, max_height):
    """The register map (byte addresses on the AXI4-Lite port), from the SystemRDL
    source ``registers.rdl`` (:func:`ridgeflow.hdl.sensor.register_map.sensor_registers`)."""
    return sensor_registers(max_width, max_height)


#: The register map at the default maxima (640 x 480).
REGISTERS = registers(640, 480)
_BY_NAME = {r.name: r for r in REGISTERS}
#: The ``id`` register's value ("RFLW").
SENSOR_ID = _BY_NAME["id"].reset
#: The sticky flags of the ``status`` register, by bit (bit ``i`` is ``STATUS_BITS[i]``;
#: a bit that no field names is ``None``).
STATUS_BITS = tuple({f.lsb: f.name for f in _BY_NAME["status"].fields}.get(b)
                    for b in range(_BY_NAME["status"].width))


def sensor_stores(config, max_width, max_height, data_width=256, obstacle_params=None,
                  obstacles=False, elaborate=True):
    """The sensor's :class:`~ridgeflow.hdl.memory.axi_frame_store.ExternalFrameStores`.

    Raw frames, derivative sets and, with the obstacle pipeline
    (``obstacles``), the temporal vote's history (``temporal_frames - 1``
    majority frames, one byte per pixel).  ``elaborate=False``: only for its
    parameters and memory map (``memory_bytes``; no unused-elaboratable
    warning).
    """
    from ridgeflow.golden.obstacle.model import ObstacleParams
    from ridgeflow.hdl.memory.axi_frame_store import ExternalFrameStores
    from ridgeflow.hdl.obstacle.spatial_majority import majority_layout
    if not isinstance(config, FlowConfig):
        config = get_config(config)
    hist = 0
    if obstacles:
        hist = (obstacle_params or ObstacleParams()).temporal_frames - 1
    stores = ExternalFrameStores(max_width, max_height, data_width=data_width,
                                 der_depth=config.derivative_sets - 1, hist_depth=hist,
                                 hist_shape=majority_layout() if hist else None)
    if not elaborate:
        stores._MustUse__silence = True     # amaranth's opt-out of the unused warning
    return stores


class Sensor(wiring.Component):
    """Camera pixels in; flow (and, with an obstacle pipeline, a mask) out.

    Parameters
    ----------
    config : FlowConfig or str
    max_width, max_height : int
    store : "external" or "onchip"
    data_width : int
        AXI4 data width (external store).
    camera : ridgeflow.golden.obstacle.model.Camera, optional
        With a camera, the sensor has the obstacle pipeline
        (:class:`~ridgeflow.hdl.obstacle.pipeline.ObstaclePipeline`, calibrated for frames of
        ``max_width x max_height``) and a ``mask`` output; the frame size is
        then fixed to the calibrated one (``frame_size`` writes are ignored).
    obstacle_params : ridgeflow.golden.obstacle.model.ObstacleParams, optional

    Members
    -------
    video : In(pixel_signature(unsigned(8)))
    flow : Out(pixel_signature(flow_layout(config)))
    ctrl : In(AXI4LiteSignature(8))
    irq : Out(1)
        Interrupt, active high: 1 from the clock after an enabled bit of
        ``irq_status`` is set until software clears it (or disables it).
    axi : Out(AXI4Signature(...)), with the external store
    mask : Out(pixel_signature(mask_layout())), with a camera
        ``obstacle`` (0 where not ``valid``), ``valid``: 0 for the start-up
        frames and for every frame whose window (flow window + the vote's
        frames) holds a damaged input frame.
    """

    def __init__(self, config="paper", max_width=640, max_height=480, store="external",
                 data_width=256, camera=None, obstacle_params=None):
        if not isinstance(config, FlowConfig):
            config = get_config(config)
        if store not in ("external", "onchip"):
            raise ValueError(f"store must be 'external' or 'onchip', not {store!r}")
        self.config, self.store = config, store
        self.max_width, self.max_height = max_width, max_height
        self.registers = registers(max_width, max_height)
        members = {
            "video": In(pixel_signature(unsigned(8))),
            "flow": Out(pixel_signature(flow_layout(config))),
            "ctrl": In(AXI4LiteSignature(8)),
            "irq": Out(1),
        }
        self.obstacles = None
        if camera is not None:
            from ridgeflow.hdl.obstacle.pipeline import ObstaclePipeline
            from ridgeflow.hdl.obstacle.temporal_vote import mask_layout
            # With external stores the vote's history is one more store there.
            history = "external" if store == "external" and \
                (obstacle_params is None or obstacle_params.temporal_frames > 1) else "onchip"
            self.obstacles = ObstaclePipeline(camera, max_width, max_height, obstacle_params,
                                              history=history)
            members["mask"] = Out(pixel_signature(mask_layout()))
        if store == "external":
            self._stores = sensor_stores(
                config, max_width, max_height, data_width, obstacle_params,
                obstacles=self.obstacles is not None and self.obstacles.history == "external")
            members["axi"] = Out(self._stores.axi.signature)
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        cfg, W, H = self.config, self.max_width, self.max_height
        m.submodules.regs = regs = RegisterFile(self.registers, addr_width=8)
        wiring.connect(m, wiring.flipped(self.ctrl), regs.bus)
        if self.obstacles is None:
            width = regs.frame_size[:16]
            height = regs.frame_size[16:]
        else:                               # calibrated for one frame size
            width, height = Const(W, 16), Const(H, 16)

        # Enable gate: when disabled, accept and drop.
        m.submodules.guard = guard = FrameGuard(unsigned(8), W, H)
        enable = regs.control[0]
        m.d.comb += [guard.i.payload.eq(self.video.payload),
                     guard.i.valid.eq(self.video.valid & enable),
                     self.video.ready.eq(guard.i.ready | ~enable),
                     guard.width.eq(width), guard.height.eq(height)]

        m.submodules.der = der = Derivatives(cfg, W, H)
        m.submodules.ofc = ofc = FlowPipeline(cfg, W, H)
        # The status flags' sources (0 where this configuration has none), by name.
        status_reg = self._register("status")
        bit_of = {f.name: f.lsb for f in status_reg.fields}
        status = {n: Const(0, 1) for n in ("store_underrun", "store_axi_error",
                                           "store_sync_error", "obstacle_error")}
        if self.store == "external":
            stores = self._stores
            m.submodules.stores = stores
            wiring.connect(m, guard.o, stores.raw_i)
            wiring.connect(m, stores.raw_o, der.i)
            if cfg.derivative_sets > 1:
                wiring.connect(m, der.o, stores.der_i)
                wiring.connect(m, stores.der_o, ofc.i)
            else:
                wiring.connect(m, der.o, ofc.i)
            wiring.connect(m, stores.axi, wiring.flipped(self.axi))
            m.d.comb += [stores.width.eq(width), stores.height.eq(height),
                         stores.base.eq(regs.store_base)]
            # The stores' flags are sticky levels: report their rising edges, and
            # clear them when software clears the status bits.
            for bit, level in (("store_underrun", stores.underrun.any()),
                               ("store_axi_error", stores.axi_error),
                               ("store_sync_error", stores.sync_error.any())):
                prev = Signal(name=f"{bit}_prev")
                m.d.sync += prev.eq(level)
                status[bit] = level & ~prev
            m.d.comb += stores.clear.eq(Cat(
                regs.status_clear[bit_of[n]]
                for n in ("store_underrun", "store_axi_error", "store_sync_error")).any())
        else:
            m.submodules.frames = frames = OnChipFrameStore(
                unsigned(8), len(cfg.derivative_taps) - 1, W, H)
            wiring.connect(m, guard.o, frames.i)
            wiring.connect(m, frames.o, der.i)
            m.d.comb += [frames.width.eq(width), frames.height.eq(height)]
            if cfg.derivative_sets > 1:
                m.submodules.dsets = dsets = OnChipFrameStore(
                    derivative_layout(), cfg.derivative_sets - 1, W, H)
                wiring.connect(m, der.o, dsets.i)
                wiring.connect(m, dsets.o, ofc.i)
                m.d.comb += [dsets.width.eq(width), dsets.height.eq(height)]
            else:
                wiring.connect(m, der.o, ofc.i)
        m.d.comb += [der.width.eq(width), der.height.eq(height),
                     ofc.width.eq(width), ofc.height.eq(height)]

        m.submodules.flow_valid = fv = FrameValidity(flow_layout(cfg), cfg.frames_needed)
        wiring.connect(m, ofc.o, fv.i)
        m.d.comb += fv.bad_frames.eq(guard.bad_frames)
        status["obstacle_error"] = Const(0, 1)
        if self.obstacles is None:
            wiring.connect(m, fv.o, wiring.flipped(self.flow))
        else:
            self._obstacle_path(m, fv, guard, regs, status)

        # Status and counters.
        status.update(short_line=guard.short_line, long_line=guard.long_line,
                      missing_sof=guard.missing_sof, early_end=guard.early_end,
                      flow_error=ofc.error)
        unknown = sorted(set(bit_of) - set(status))
        if unknown:
            raise ValueError(f"status bits {', '.join(unknown)} of registers.rdl have no "
                             f"source in the sensor core")
        name_of = {b: n for n, b in bit_of.items()}
        m.d.comb += regs.status.eq(Cat(*(status[name_of[b]] if b in name_of else Const(0, 1)
                                         for b in range(status_reg.width))))
        prev_num = Signal.like(guard.frame_number)
        m.d.sync += prev_num.eq(guard.frame_number)
        with m.If(guard.frame_number != prev_num):      # a frame started; the last is final
            m.d.sync += [regs.frames_in.eq(regs.frames_in + 1),
                         regs.frames_bad.eq(regs.frames_bad
                                            + guard.bad_frames.bit_select(prev_num, 1))]
        with m.If(self.flow.valid & self.flow.ready & self.flow.payload.sof):
            m.d.sync += regs.frames_flow.eq(regs.frames_flow + 1)
        flow_done = self._frame_done(m, self.flow, height, "flow")
        self._count_clamped(m, regs.flow_clamped, flow_done)

        # Interrupt: the events, and irq while an enabled one is set.
        irq_bits = {f.name: f.lsb for f in self._register("irq_status").fields}
        events = {"flow_done": flow_done,
                  "mask_done": Const(0, 1) if self.obstacles is None else
                  self._frame_done(m, self.mask, Const(H, 16), "mask"),
                  "error": regs.status.any()}
        if set(events) != set(irq_bits):
            raise ValueError(f"irq_status fields {sorted(irq_bits)} of registers.rdl are "
                             f"not the sensor core's events {sorted(events)}")
        m.d.comb += regs.irq_status.eq(Cat(*(events[n] for n in sorted(irq_bits,
                                                                       key=irq_bits.get))))
        m.d.sync += self.irq.eq((regs.irq_status_flags & regs.irq_enable).any())
        return m

    def _count_clamped(self, m, register, frame_done):
        """The range guard: count the flow stream's ``clamped`` pixels per frame and
        latch the count into ``register`` with the frame's last pixel (``frame_done``,
        from :meth:`_frame_done`)."""
        flow = self.flow
        p = flow.payload
        count = Signal(range(self.max_width * self.max_height + 1), name="clamped_count")
        total = Mux(p.sof, 0, count) + p.data.clamped
        with m.If(flow.valid & flow.ready):
            m.d.sync += count.eq(total)
        with m.If(frame_done):
            m.d.sync += register.eq(total)

    @staticmethod
    def _frame_done(m, stream, height, name):
        """A one-clock pulse with the transfer of an output frame's last pixel (the end
        of its ``height``-th line, ``height`` taken at the frame's start)."""
        p = stream.payload
        take = stream.valid & stream.ready
        row = Signal(16, name=f"{name}_row")
        rows = Signal(16, name=f"{name}_rows")
        cur_row = Mux(p.sof, 0, row)
        cur_rows = Mux(p.sof, height, rows)
        done = Signal(name=f"{name}_done")
        m.d.comb += done.eq(take & p.eol & (cur_row + 1 == cur_rows))
        with m.If(take):
            with m.If(p.sof):
                m.d.sync += rows.eq(height)
            with m.If(p.eol):
                m.d.sync += row.eq(cur_row + 1)
            with m.Elif(p.sof):
                m.d.sync += row.eq(0)
        return done

    def _register(self, name):
        return next(r for r in self.registers if r.name == name)

    def mask_window(self):
        """Input frames behind one mask frame: the flow window and the vote's frames."""
        return self.config.frames_needed + self.obstacles.params.temporal_frames

    def _obstacle_path(self, m, fv, guard, regs, status):
        """flow -> fork -> flow out / obstacle pipeline -> FrameValidity -> mask out."""
        from ridgeflow.hdl.stream.pixel import pixel_layout
        from ridgeflow.hdl.stream.fork import StreamFork
        from ridgeflow.hdl.obstacle.temporal_vote import mask_layout

        cfg = self.config
        m.submodules.fork = fork = StreamFork(pixel_layout(flow_layout(cfg)), 2)
        wiring.connect(m, fv.o, fork.i)
        wiring.connect(m, fork.o0, wiring.flipped(self.flow))
        m.submodules.obstacles = obs = self.obstacles
        if obs.history == "external":
            wiring.connect(m, obs.hist_o, self._stores.hist_i)
            wiring.connect(m, self._stores.hist_o, obs.hist_i)
        f = fork.o1.payload
        m.d.comb += [
            obs.i.valid.eq(fork.o1.valid), fork.o1.ready.eq(obs.i.ready),
            obs.i.payload.data.v.eq(f.data.v), obs.i.payload.data.valid.eq(f.data.valid),
            obs.i.payload.sof.eq(f.sof), obs.i.payload.eol.eq(f.eol),
        ]
        m.submodules.mask_valid = mv = FrameValidity(mask_layout(), self.mask_window())
        wiring.connect(m, obs.o, mv.i)
        m.d.comb += mv.bad_frames.eq(guard.bad_frames)
        o = mv.o.payload
        m.d.comb += [
            self.mask.valid.eq(mv.o.valid), mv.o.ready.eq(self.mask.ready),
            self.mask.payload.sof.eq(o.sof), self.mask.payload.eol.eq(o.eol),
            self.mask.payload.data.valid.eq(o.data.valid),
            self.mask.payload.data.obstacle.eq(o.data.obstacle & o.data.valid),
        ]
        with m.If(self.mask.valid & self.mask.ready & self.mask.payload.sof):
            m.d.sync += regs.frames_mask.eq(regs.frames_mask + 1)
        with m.If(obs.estimate):
            m.d.sync += [regs.yaw.eq(Mux(obs.rho_known, obs.rho, 0)),
                         regs.translation.eq(Mux(obs.speed_known, saturate(obs.speed_k, 32), 0))]
        prev = Signal(name="obstacle_error_prev")          # the sticky level's rising edge
        m.d.sync += prev.eq(obs.error)
        status["obstacle_error"] = obs.error & ~prev


def build_sensor(config="paper", max_width=640, max_height=480, store="external",
                 data_width=256, camera=None, obstacle_params=None):
    return Sensor(config, max_width, max_height, store, data_width, camera, obstacle_params)
