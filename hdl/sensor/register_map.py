"""The sensor's register map, read from its SystemRDL source (``registers.rdl``).

``registers.rdl`` beside this module is the one description of the AXI4-Lite
registers: :func:`sensor_registers` compiles it with `systemrdl-compiler
<https://systemrdl-compiler.readthedocs.io>`_ for the elaboration maxima (its
parameters ``MAX_WIDTH``, ``MAX_HEIGHT``) and turns every register into a
:class:`~ridgeflow.hdl.memory.axi_lite.Register` with its
:class:`~ridgeflow.hdl.memory.axi_lite.Field` s, which
:class:`~ridgeflow.hdl.memory.axi_lite.RegisterFile` implements; the C header, the
HTML page and the IP-XACT memory map (:mod:`ridgeflow.sim.toolchain.package`)
come from the same compiled model (:func:`compile_register_map`).

SystemRDL access of a field -> register access:

=================================================  =========
``sw = r; hw = na`` (a constant: its reset value)   ``const``
``sw = r; hw = w`` (driven by the core)             ``ro``
``sw = rw; hw = r`` (written by software)           ``rw``
``sw = rw; onwrite = woclr; hwset`` (sticky flags)  ``w1c``
=================================================  =========

All fields of one register must have the same access; anything else is
rejected with a ValueError naming the register and the field.
"""

from __future__ import annotations

import functools
from pathlib import Path

from ridgeflow.hdl.memory.axi_lite import Field, Register

__all__ = ["RDL_PATH", "compile_register_map", "sensor_registers", "field_access"]

#: The SystemRDL source of the register map.
RDL_PATH = Path(__file__).resolve().with_name("registers.rdl")
#: Name of the register map's addrmap (and of the generated C identifiers' prefix).
ADDRMAP = "ridgeflow_sensor"


def compile_register_map(max_width=640, max_height=480, inst_name="ridgeflow"):
    """The elaborated SystemRDL model (``systemrdl.node.RootNode``) for these maxima.

    ``inst_name`` names the top instance (PeakRDL-cheader derives its macro
    prefix from it: ``RIDGEFLOW__STATUS__SHORT_LINE_bm``).
    """
    from systemrdl import RDLCompileError, RDLCompiler
    for name, v in (("max_width", max_width), ("max_height", max_height)):
        if not isinstance(v, int) or not 1 <= v < 1 << 16:
            raise ValueError(f"{name} must be an integer in [1, 65535], not {v!r}")
    rdlc = RDLCompiler()
    try:
        rdlc.compile_file(str(RDL_PATH))
        return rdlc.elaborate(ADDRMAP, inst_name,
                              parameters={"MAX_WIDTH": max_width, "MAX_HEIGHT": max_height})
    except RDLCompileError as e:
        raise ValueError(f"{RDL_PATH.name} does not compile: {e}") from None


def field_access(field) -> str:
    """The :class:`~ridgeflow.hdl.memory.axi_lite.Register` access kind of a SystemRDL
    field node (see the module docstring)."""
    from systemrdl.rdltypes import AccessType, OnWriteType
    sw, hw = field.get_property("sw"), field.get_property("hw")
    onwrite, hwset = field.get_property("onwrite"), field.get_property("hwset")
    if sw == AccessType.r and hw == AccessType.na and not hwset:
        return "const"
    if sw == AccessType.r and hw == AccessType.w and not hwset:
        return "ro"
    if sw == AccessType.rw and hw == AccessType.r and onwrite is None and not hwset:
        return "rw"
    if sw == AccessType.rw and onwrite == OnWriteType.woclr and hwset and hw == AccessType.na:
        return "w1c"
    raise ValueError(f"register {field.parent.inst_name} field {field.inst_name}: access "
                     f"sw={sw.name} hw={hw.name} onwrite={getattr(onwrite, 'name', None)} "
                     f"hwset={hwset} is not one the register file implements")


def _doc(node):
    text = node.get_property("desc") or node.get_property("name") or ""
    return " ".join(text.split())


@functools.lru_cache(maxsize=16)
def _registers(max_width, max_height):
    root = compile_register_map(max_width, max_height)
    out = []
    for reg in root.top.registers():
        if reg.is_array:
            raise ValueError(f"register {reg.inst_name}: arrays are not supported")
        if reg.get_property("regwidth") != 32:
            raise ValueError(f"register {reg.inst_name}: regwidth must be 32")
        fields = sorted(reg.fields(), key=lambda f: f.lsb)
        kinds = {field_access(f) for f in fields}
        if len(kinds) != 1:
            raise ValueError(f"register {reg.inst_name}: fields of different access "
                             f"({', '.join(sorted(kinds))})")
        access = kinds.pop()
        reset = 0
        for f in fields:
            r = f.get_property("reset")
            if access in ("const", "rw") and r is None:
                raise ValueError(f"register {reg.inst_name} field {f.inst_name}: "
                                 f"a {access} field needs a reset value")
            reset |= (r or 0) << f.lsb
        out.append(Register(
            reg.inst_name, reg.address_offset, max(f.msb for f in fields) + 1, access,
            reset=reset if access in ("const", "rw") else 0, doc=_doc(reg),
            fields=tuple(Field(f.inst_name, f.lsb, f.width, _doc(f)) for f in fields)))
    return tuple(out)


def sensor_registers(max_width=640, max_height=480) -> list[Register]:
    """The sensor's registers for these elaboration maxima, from ``registers.rdl``."""
    return list(_registers(max_width, max_height))
