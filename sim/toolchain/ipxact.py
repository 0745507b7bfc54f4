"""IP-XACT (IEEE 1685-2014) description of the exported sensor: ``component.xml``.

:func:`component_xml` writes the component of a
:class:`~ridgeflow.hdl.sensor.top.SensorTop`:

- ``busInterfaces``: the top's :meth:`~ridgeflow.hdl.sensor.top.SensorTop.interfaces`
  (the same ones its Vivado ``X_INTERFACE_INFO`` attributes name: ``xilinx.com``
  ``axis`` / ``aximm`` / ``clock`` / ``reset`` bus definitions with their RTL
  abstractions, every port mapped to its logical name, the interface parameters);
  the AXI4-Lite slave references the register memory map, the AXI4 master its
  address space;
- ``addressSpaces``: the AXI4 master's (``2^ADDR_WIDTH`` bytes, ``DATA_WIDTH`` bits);
- ``memoryMaps``: the registers and fields of the SystemRDL source, written by
  PeakRDL-ipxact from the compiled model;
- ``model``: one RTL view, its Verilog module, and every port with its direction
  and width;
- ``fileSets``: the Verilog (``rtl``), the C header and driver (``sw``);
- ``parameters``: the generation parameters (frame size maxima, flow
  configuration, AXI data width, stream widths, obstacle pipeline, reset), fixed in
  the Verilog (``resolve="immediate"``).

:func:`read_component` parses a ``component.xml`` back with ipyxact's bindings of
the IEEE 1685-2014 schema (and PeakRDL-ipxact's importer for the memory map), for
the checks of ``ridgeflow package`` and its tests.  Both need the project's ``ip``
extra.
"""

from __future__ import annotations

import tempfile
from collections import Counter
import xml.etree.ElementTree as ET
from pathlib import Path

from amaranth.hdl import Shape
from amaranth.lib.wiring import In

from ridgeflow.sim.errors import InputError

__all__ = ["NS", "VENDOR", "LIBRARY", "component_xml", "read_component", "top_ports"]

NS = "http://www.accellera.org/XMLSchema/IPXACT/1685-2014"
XSI = "http://www.w3.org/2001/XMLSchema-instance"
VENDOR, LIBRARY = "ridgeflow", "ip"


def _e(parent, tag, text=None, **attrs):
    el = ET.SubElement(parent, f"{{{NS}}}{tag}", {k: str(v) for k, v in attrs.items()})
    if text is not None:
        el.text = str(text)
    return el


def _vlnv(parent, tag, vlnv):
    vendor, library, name, version = vlnv
    return _e(parent, tag, vendor=vendor, library=library, name=name, version=version)


def top_ports(top) -> dict:
    """``{port: (direction "in" / "out", width)}`` of a SensorTop, in port order."""
    return {name: ("in" if m.flow == In else "out", Shape.cast(m.shape).width)
            for name, m in top.signature.members.items()}


def _memory_maps(max_width, max_height):
    """The ``memoryMaps`` element PeakRDL-ipxact writes for the register map."""
    from ridgeflow.hdl.sensor.register_map import compile_register_map
    try:
        from peakrdl_ipxact import IPXACTExporter, Standard
    except ImportError:
        raise InputError("peakrdl-ipxact is not installed (pip install -e \".[ip]\")") from None
    root = compile_register_map(max_width, max_height)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "regs.xml"
        IPXACTExporter(standard=Standard.IEEE_1685_2014, vendor=VENDOR, library=LIBRARY) \
            .export(root.top, str(path), component_name="registers")
        tree = ET.parse(path)
    maps = tree.getroot().find(f"{{{NS}}}memoryMaps")
    maps.find(f"{{{NS}}}memoryMap/{{{NS}}}name").text = "registers"
    return maps


def component_xml(top, name, parameters, files, version="0.1.0",
                  description="") -> str:
    """The component of SensorTop ``top`` (module ``name``) as IEEE 1685-2014 XML.

    ``parameters``: ``{name: value}`` (int or str); ``files``: ``{file set:
    [(path relative to component.xml, IP-XACT fileType, is include file)]}``.
    """
    ET.register_namespace("ipxact", NS)
    ET.register_namespace("xsi", XSI)
    comp = ET.Element(f"{{{NS}}}component", {
        f"{{{XSI}}}schemaLocation": f"{NS} {NS}/index.xsd"})
    for tag, text in (("vendor", VENDOR), ("library", LIBRARY), ("name", name),
                      ("version", version)):
        _e(comp, tag, text)
    ifs = top.interfaces()
    bis = _e(comp, "busInterfaces")
    for b in ifs:
        bi = _e(bis, "busInterface")
        _e(bi, "name", b.name)
        _vlnv(bi, "busType", b.vlnv)
        at = _e(_e(bi, "abstractionTypes"), "abstractionType")
        _vlnv(at, "abstractionRef", b.abstraction_vlnv)
        pms = _e(at, "portMaps")
        for phys, logical in b.ports.items():
            pm = _e(pms, "portMap")
            _e(_e(pm, "logicalPort"), "name", logical)
            _e(_e(pm, "physicalPort"), "name", phys)
        mode = _e(bi, b.mode)
        if b.name == "s_axi_ctrl":
            _e(mode, "memoryMapRef", memoryMapRef="registers")
        elif b.kind == "aximm" and b.mode == "master":
            _e(mode, "addressSpaceRef", addressSpaceRef=b.name)
        if b.parameters:
            ps = _e(bi, "parameters")
            for k, v in b.parameters.items():
                p = _e(ps, "parameter", parameterId=f"{b.name}.{k}", resolve="immediate")
                _e(p, "name", k)
                _e(p, "value", v if isinstance(v, int) else f'"{v}"')
    masters = [b for b in ifs if b.kind == "aximm" and b.mode == "master"]
    if masters:
        spaces = _e(comp, "addressSpaces")
        for b in masters:
            sp = _e(spaces, "addressSpace")
            _e(sp, "name", b.name)
            _e(sp, "range", f"'h{1 << b.parameters['ADDR_WIDTH']:x}")
            _e(sp, "width", b.parameters["DATA_WIDTH"])
    comp.append(_memory_maps(top.sensor.max_width, top.sensor.max_height))
    model = _e(comp, "model")
    view = _e(_e(model, "views"), "view")
    _e(view, "name", "rtl")
    _e(view, "componentInstantiationRef", "verilog_rtl")
    inst = _e(_e(model, "instantiations"), "componentInstantiation")
    _e(inst, "name", "verilog_rtl")
    _e(inst, "language", "verilog")
    _e(inst, "moduleName", name)
    _e(_e(inst, "fileSetRef"), "localName", "rtl")
    ports = _e(model, "ports")
    for pname, (direction, width) in top_ports(top).items():
        port = _e(ports, "port")
        _e(port, "name", pname)
        wire = _e(port, "wire")
        _e(wire, "direction", direction)
        if width > 1:
            vec = _e(_e(wire, "vectors"), "vector")
            _e(vec, "left", width - 1)
            _e(vec, "right", 0)
    fsets = _e(comp, "fileSets")
    for set_name, entries in files.items():
        fs = _e(fsets, "fileSet")
        _e(fs, "name", set_name)
        for path, file_type, include in entries:
            f = _e(fs, "file")
            _e(f, "name", path)
            _e(f, "fileType", file_type)
            if include:
                _e(f, "isIncludeFile", "true")
    if description:
        _e(comp, "description", description)
    ps = _e(comp, "parameters")
    for k, v in parameters.items():
        p = _e(ps, "parameter", parameterId=k, resolve="immediate",
               type="int" if isinstance(v, int) else "string")
        _e(p, "name", k)
        _e(p, "value", v if isinstance(v, int) else f'"{v}"')
    ET.indent(comp)
    return ET.tostring(comp, encoding="unicode", xml_declaration=True) + "\n"


def _value(text):
    text = (text or "").strip()
    if text.startswith('"') and text.endswith('"'):
        return text[1:-1]
    if text.startswith("'h"):
        return int(text[2:], 16)
    return int(text)


def _schema_roundtrip(path):
    """The component parsed with ipyxact's IEEE 1685-2014 bindings; raises InputError for
    type warnings or for elements the bindings dropped (not in the schema)."""
    import io
    try:
        from ipyxact import ipxact2014 as ix
    except ImportError:
        raise InputError("ipyxact (and lxml, six) are not installed "
                         "(pip install -e \".[ip]\")") from None
    collector = ix.GdsCollector_()
    root = ix.parsexml_(str(path), None).getroot()
    tag, cls = ix.get_root_tag(root)
    if cls is None or tag != "component":
        raise InputError(f"{path}: not an IP-XACT 1685-2014 component (root {root.tag})")
    obj = cls.factory()
    obj.build(root, gds_collector_=collector)
    if collector.get_messages():
        raise InputError(f"{path}: " + "; ".join(collector.get_messages()))
    out = io.StringIO()
    obj.export(out, 0, name_="component",
               namespacedef_=f'xmlns:ipxact="{NS}" xmlns:xsi="{XSI}"', pretty_print=True)
    again = ET.fromstring(out.getvalue())
    original = ET.parse(path).getroot()

    # The bindings write back what they understood (plus defaults such as
    # bitSteering): an element of the file they dropped is not where the schema has it.
    def tags(el):
        return Counter(e.tag.split("}")[-1] for e in el.iter())
    lost = sorted(t for t, n in tags(original).items() if tags(again)[t] < n)
    if lost:
        raise InputError(f"{path}: elements the 1685-2014 schema does not place there: "
                         f"{', '.join(lost)}")
    return obj


def read_component(path) -> dict:
    """What a ``component.xml`` says, parsed back (see the module docstring): the file
    must go through ipyxact's IEEE 1685-2014 bindings without a warning or a dropped
    element; the values are then read from it.

    ``{"vlnv", "module", "ports": {name: (direction, width)}, "interfaces": {name:
    {"kind", "mode", "ports": {physical: logical}, "parameters"}}, "registers": {name:
    {"offset", "fields": {name: (lsb, width, access, reset or None)}}},
    "parameters": {name: value}, "files": {set: [name]}}``.
    """
    path = Path(path)
    _schema_roundtrip(path)
    q = {"x": NS}
    comp = ET.parse(path).getroot()

    def text(el, p):
        return el.findtext(p, namespaces=q)

    out = {"vlnv": tuple(text(comp, f"x:{t}") for t in ("vendor", "library", "name", "version")),
           "module": text(comp, "x:model/x:instantiations/x:componentInstantiation/"
                                "x:moduleName"),
           "ports": {}, "interfaces": {}, "parameters": {}, "files": {}}
    for p in comp.iterfind("x:model/x:ports/x:port", q):
        vec = p.find("x:wire/x:vectors/x:vector", q)
        width = 1 if vec is None else _value(text(vec, "x:left")) - _value(text(vec, "x:right")) + 1
        out["ports"][text(p, "x:name")] = (text(p, "x:wire/x:direction"), width)
    for bi in comp.iterfind("x:busInterfaces/x:busInterface", q):
        mode = next((m for m in ("master", "slave") if bi.find(f"x:{m}", q) is not None), None)
        out["interfaces"][text(bi, "x:name")] = {
            "kind": bi.find("x:busType", q).get("name"), "mode": mode,
            "ports": {text(pm, "x:physicalPort/x:name"): text(pm, "x:logicalPort/x:name")
                      for pm in bi.iterfind("x:abstractionTypes/x:abstractionType/"
                                            "x:portMaps/x:portMap", q)},
            "parameters": {text(p, "x:name"): _value(text(p, "x:value"))
                           for p in bi.iterfind("x:parameters/x:parameter", q)}}
    out["parameters"] = {text(p, "x:name"): _value(text(p, "x:value"))
                         for p in comp.iterfind("x:parameters/x:parameter", q)}
    out["files"] = {text(fs, "x:name"): [text(f, "x:name") for f in fs.iterfind("x:file", q)]
                    for fs in comp.iterfind("x:fileSets/x:fileSet", q)}
    out["registers"] = _read_registers(path)
    return out


def _read_registers(path):
    """The memory map through PeakRDL-ipxact's importer (a SystemRDL model again)."""
    from systemrdl import RDLCompiler
    from systemrdl.rdltypes import AccessType, OnWriteType
    from peakrdl_ipxact import IPXACTImporter
    rdlc = RDLCompiler()
    IPXACTImporter(rdlc).import_file(str(path))
    root = rdlc.elaborate()
    regs = {}
    for reg in root.top.descendants():
        if not hasattr(reg, "fields") or reg.__class__.__name__ != "RegNode":
            continue
        fields = {}
        for f in reg.fields():
            sw, onwrite = f.get_property("sw"), f.get_property("onwrite")
            access = {AccessType.r: "ro", AccessType.rw: "rw", AccessType.w: "wo"}.get(sw, "?")
            if onwrite == OnWriteType.woclr:
                access = "w1c"
            fields[f.inst_name] = (f.lsb, f.width, access, f.get_property("reset"))
        regs[reg.inst_name] = {"offset": reg.address_offset, "fields": fields}
    return regs
