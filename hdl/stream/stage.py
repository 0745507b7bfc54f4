"""A pipeline builder: register stages that carry valid and the sideband with the data.

A block builds its datapath stage by stage (``d = skid.o.payload.data``)::

    def _build(self, m):
        p = Pipeline(m, skid.o, group=4)          # valid, sof, eol from the stream
        x1 = p.stage({"a": d.a * d.b, "c": d.c})  # one register stage
        s1 = p.reg(d.c + 1)                       # beside it, in the same stage
        x2 = p.stage(x1["a"] + s1)
        p.cut()                                   # the next stage is an elastic boundary
        x3 = p.stage(x2 >> 2)
        p.output(self.o, x3)                      # the output register, the last stage
        return p                                  # p.latency: 4, counted, not written down

and calls it from ``elaborate``; a block that states its latency before it is
elaborated asks :func:`built_latency` ``(self._build)``.

Every stage registers the stage's valid and the sideband (by default the
``sof`` and ``eol`` of a :func:`~ridgeflow.hdl.stream.pixel.pixel_layout`)
with its values, so they cannot fall out of step with the data.

*Enables.*  The stages form *groups*; the registers of a group share one clock
enable, ``ce = ~valid_last | ready``, where ``valid_last`` is the valid of the
group's last stage and ``ready`` the readiness of what follows the group (the
next group's elastic boundary, or the output stream's ``ready``): stages
advance together when the group's last stage is empty or handed on, and
bubbles are closed at the group's end.  A group's first stage, other than the
first group's, is an *elastic boundary*: a
:class:`~ridgeflow.hdl.stream.skid_buffer.SkidBuffer` whose ``i.ready`` is a
register, so no group's enable depends on a later group's.  With ``group=N``
an elastic boundary starts a new group once a group has ``N`` register
stages; ``cut()`` starts one at the next stage.  An enable therefore reaches
the registers of at most ``N`` stages (:attr:`Pipeline.enable_fanout` lists
the flip-flops each one drives, valid and sideband included); a skid buffer's
registers are under two enables of its own (``~o.valid | o.ready`` over its
output register and ``valid`` flag, ``~spare_valid`` over its spare entry).

The block may read a stage's :attr:`Pipeline.valid`, :attr:`Pipeline.sideband`
and :attr:`Pipeline.enable` for logic beside the stages (an accumulator that
advances with them), and :meth:`Pipeline.hold` a group while a side output
waits.

Latency: one clock per stage (an elastic boundary, like a register stage, is
one clock): :attr:`Pipeline.latency` after :meth:`Pipeline.output`.
Throughput: one transfer per clock, sustained, under any pattern of input
gaps and output back-pressure; order kept, nothing lost or duplicated.
"""

from amaranth.hdl import Cat, Fragment, Module, Signal, Value, unsigned
from amaranth.lib import data

from ridgeflow.hdl.stream.skid_buffer import SkidBuffer

__all__ = ["Pipeline", "built_latency"]


def built_latency(build):
    """The latency of the :class:`Pipeline` that ``build(m)`` builds into a module ``m``
    and returns, built into a scratch module (elaborated, then dropped)."""
    m = Module()
    latency = build(m).latency
    Fragment.get(m, None)           # used: no warnings about unused elaboratables
    return latency


class _Group:
    """Stages under one clock enable."""

    def __init__(self, index, name):
        self.index = index
        self.enable = Signal(name=f"{name}_ce{index}")
        self.holds = []
        self.flops = 0          #: flip-flops driven by ``enable``
        self.stages = 0


class _Elastic:
    """An elastic boundary being filled: its inputs, and the signals that will
    read its output register."""

    def __init__(self, valid):
        self.valid_in = valid
        self.entries = []       #: (value, output signal)


class Pipeline:
    """Build a pipeline of register stages with bounded clock enables.

    Parameters
    ----------
    m : :class:`~amaranth.hdl.Module`
        The module the stages are added to.
    i : stream interface, optional
        The input stream (``valid``, ``ready``, ``payload``); the pipeline drives
        its ``ready``.  The sideband defaults to the payload's ``sof`` and
        ``eol`` fields (those it has).
    valid : value-like, optional
        Instead of ``i``: the input's valid; the block drives its inputs'
        readies from :attr:`ready` (a transfer is ``valid & ready``, :attr:`take`).
    sideband : dict of value-like, optional
        Sideband carried with every stage (name -> value at the input).
    group : int or None
        Stages per enable: an elastic boundary after every ``group`` stages
        (None: one group, unless :meth:`cut` is called).
    name : str
        Prefix of the signals' names.

    Attributes
    ----------
    ready : Signal
        The input is accepted (with its valid) on this clock.
    take : Value
        ``valid & ready`` at the input.
    valid : Value
        Valid of the last stage built (the input's before the first stage).
    sideband : dict of Value
        The sideband of the last stage built.
    enable : Signal
        The clock enable of the last stage built (the stages' registers
        load when it is high).
    latency : int
        Stages built so far (the output register included).
    enable_fanout : list of int
        Flip-flops each of the pipeline's own enables drives, one per group
        (0 for a group that is an elastic boundary alone, such as an output
        behind a cut: its enable is the output's ``ready``).

    Raises
    ------
    TypeError
        If neither or both of ``i`` and ``valid`` are given, or ``group`` is
        not a positive integer or None.
    """

    def __init__(self, m, i=None, *, valid=None, sideband=None, group=None, name="p"):
        if (i is None) == (valid is None):
            raise TypeError("Pipeline needs an input stream i or an input valid, not both")
        if group is not None and (not isinstance(group, int) or isinstance(group, bool)
                                  or group < 1):
            raise TypeError(f"Pipeline group must be a positive integer or None, not {group!r}")
        self._m = m
        self._name = name
        self._group_size = group
        self._groups = [_Group(0, name)]
        self._cut_next = False
        self._elastic = None
        self._closed = False
        self._stages = 0
        if i is not None:
            if sideband is None:
                layout = i.payload.shape()
                fields = layout.members if isinstance(layout, data.StructLayout) else {}
                sideband = {k: i.payload[k] for k in ("sof", "eol") if k in fields}
            valid = i.valid
        self._input = i
        self.valid = Value.cast(valid)
        self.sideband = {k: Value.cast(v) for k, v in (sideband or {}).items()}
        self.ready = self._groups[0].enable
        self.take = self.valid & self.ready
        if i is not None:
            m.d.comb += i.ready.eq(self.ready)

    # ------------------------------------------------------------------ queries

    @property
    def enable(self):
        return self._groups[-1].enable

    @property
    def latency(self):
        return self._stages

    @property
    def enable_fanout(self):
        return [g.flops for g in self._groups]

    # ----------------------------------------------------------------- building

    def stage(self, values, name=None, shape=None):
        """Register ``values`` (a value, or a list or dict of them, nested) as the
        next stage, with the valid and the sideband of the stage before.  Returns
        the registered values in the same form.  ``shape``: the registers' shape
        (in the same form, or a dict for some fields of a dict; by default each
        value's own), to which the value is truncated or extended."""
        self._check_open()
        self._begin_stage()
        return self._store(values, name or f"{self._name}_s{self._stages}", shape)

    def reg(self, value, name=None, shape=None):
        """Register ``value`` (computed from what the last stage was computed
        from) in the last stage, beside its values.  Returns it registered
        (``shape`` as for :meth:`stage`)."""
        self._check_open()
        if self._stages == 0:
            raise ValueError("Pipeline.reg needs a stage to put the register in")
        return self._store(value, name or f"{self._name}_s{self._stages}_r", shape)

    def cut(self):
        """Make the next stage an elastic boundary (the start of a new group)."""
        self._check_open()
        self._cut_next = True

    def hold(self, condition):
        """Stall the last stage's group (and, through its enable, the groups
        before it as they fill) while ``condition`` is high."""
        self._check_open()
        self._groups[-1].holds.append(Value.cast(condition))

    def output(self, o, data_value):
        """The last stage: ``o.payload.data`` gets ``data_value`` (a value, or a
        list or dict for an array or struct data), the sideband fields of
        ``o.payload`` this stage's sideband, ``o.valid`` its valid.  Closes the
        pipeline."""
        self._check_open()
        self._begin_stage(o)
        m = self._m
        if self._elastic is not None:
            for k, sig in self.sideband.items():
                m.d.comb += o.payload[k].eq(sig)
            outs = self._store(data_value, f"{self._name}_out")
            self._assign(o.payload.data, outs, comb=True)
            self._finish_elastic()
            m.d.comb += o.valid.eq(self.valid)
            self._close_group(self._groups[-1], o.ready)
        else:
            g = self._groups[-1]
            with m.If(g.enable):
                self._assign(o.payload.data, data_value, comb=False)
            g.flops += len(Value.cast(o.payload.data))
            if g.holds:
                # held but handed on: the output is empty from the next clock
                with m.If(~g.enable & o.ready):
                    m.d.sync += o.valid.eq(0)
            self._close_group(g, o.ready)
        self._closed = True

    # ------------------------------------------------------------------ details

    def _check_open(self):
        if self._closed:
            raise ValueError("Pipeline is closed: output() was its last stage")

    def _begin_stage(self, o=None):
        """Start a stage: an elastic boundary or a register stage of the current group;
        valid and the sideband move into it."""
        if self._elastic is not None:
            self._finish_elastic()
        g = self._groups[-1]
        elastic = self._cut_next or (self._group_size is not None and self._stages > 0
                                     and g.stages >= self._group_size)
        self._cut_next = False
        self._stages += 1
        if elastic:
            self._start_elastic()
            return
        g.stages += 1
        if o is not None:
            valid_reg = o.valid
            side_regs = {k: o.payload[k] for k in self.sideband}
        else:
            valid_reg = Signal(name=f"{self._name}_s{self._stages}_valid")
            side_regs = {k: Signal(name=f"{self._name}_s{self._stages}_{k}")
                         for k in self.sideband}
        self._register_control(g, valid_reg, side_regs)

    def _register_control(self, g, valid_reg, side_regs):
        """The stage's valid and sideband registers, under the group's enable."""
        with self._m.If(g.enable):
            self._m.d.sync += valid_reg.eq(self.valid)
            self._m.d.sync += [side_regs[k].eq(v) for k, v in self.sideband.items()]
        g.flops += 1 + len(side_regs)
        self.valid, self.sideband = valid_reg, side_regs

    def _start_elastic(self):
        """The next stage is a skid buffer: the group before it is closed with the
        skid buffer's ``i.ready``; a new group starts with it."""
        g = self._groups[-1]
        g.last_valid = self.valid
        # a held group hands nothing on: its last stage stays (the skid buffer
        # would take it while it stays, and take it again)
        offered = self.valid
        for h in g.holds:
            offered = offered & ~h
        self._elastic = el = _Elastic(offered)
        self._elastic_ready = Signal(name=f"{self._name}_cut{len(self._groups)}_ready")
        side_out = {}
        for k, v in self.sideband.items():
            side_out[k] = Signal(name=f"{self._name}_s{self._stages}_{k}")
            el.entries.append((v, side_out[k]))
        self.valid = Signal(name=f"{self._name}_s{self._stages}_valid")
        self.sideband = side_out
        el.valid_out = self.valid
        self._groups.append(_Group(len(self._groups), self._name))

    def _finish_elastic(self):
        """Build the skid buffer of the pending elastic boundary (its payload: every
        value registered in its stage)."""
        el, self._elastic = self._elastic, None
        m = self._m
        width = sum(len(Value.cast(v)) for v, _ in el.entries)
        skid = SkidBuffer(unsigned(max(width, 1)))
        m.submodules[f"{self._name}_cut{len(self._groups) - 1}"] = skid
        m.d.comb += [skid.i.valid.eq(el.valid_in),
                     skid.i.payload.eq(Cat(*(v for v, _ in el.entries))),
                     el.valid_out.eq(skid.o.valid),
                     skid.o.ready.eq(self._elastic_ready)]
        off = 0
        for v, sig in el.entries:
            w = len(Value.cast(v))
            m.d.comb += sig.eq(skid.o.payload[off:off + w])
            off += w
        self._close_group(self._groups[-2], skid.i.ready)
        # the new group's enable is what the skid buffer's output register waits for
        m.d.comb += self._elastic_ready.eq(self._groups[-1].enable)

    def _close_group(self, g, ready_after):
        """Drive the enable of group ``g``: its last stage empty or handed on, and
        none of its holds."""
        last_valid = self.valid if g is self._groups[-1] else g.last_valid
        ce = (~last_valid | ready_after) if g.stages else Value.cast(ready_after)
        for h in g.holds:
            ce = ce & ~h
        self._m.d.comb += g.enable.eq(ce)

    def _store(self, values, name, shape=None):
        """Register ``values`` in the current stage (a register or an elastic boundary)."""
        if isinstance(values, dict):
            shapes = shape if isinstance(shape, dict) else {}
            return {k: self._store(v, f"{name}_{k}", shapes.get(k)) for k, v in values.items()}
        if isinstance(values, (list, tuple)):
            shapes = shape if isinstance(shape, (list, tuple)) else [None] * len(values)
            return [self._store(v, f"{name}_{k}", s) for k, (v, s)
                    in enumerate(zip(values, shapes))]
        if shape is None:
            shape = values.shape() if isinstance(values, data.View) \
                else Value.cast(values).shape()
        sig = Signal(shape, name=name)
        if self._elastic is not None:
            # the value as the register would hold it: truncated or extended to its shape
            fitted = Signal(shape, name=f"{name}_in")
            self._m.d.comb += fitted.eq(values)
            self._elastic.entries.append((Value.cast(fitted), sig))
        else:
            g = self._groups[-1]
            with self._m.If(g.enable):
                self._m.d.sync += sig.eq(values)
            g.flops += len(Value.cast(sig))
        return sig

    def _assign(self, target, values, comb):
        """``target`` (a view or value) from ``values`` (value, list or dict)."""
        dom = self._m.d.comb if comb else self._m.d.sync
        if isinstance(values, dict):
            for k, v in values.items():
                self._assign(target[k], v, comb)
        elif isinstance(values, (list, tuple)):
            for k, v in enumerate(values):
                self._assign(target[k], v, comb)
        else:
            dom += target.eq(values)
