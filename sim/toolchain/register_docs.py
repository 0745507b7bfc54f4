"""The register map for software and people: a C header and an HTML page, by PeakRDL.

Both come from the SystemRDL source of the hardware's register file
(``hdl/sensor/registers.rdl``, compiled by
:func:`ridgeflow.hdl.sensor.register_map.compile_register_map` for the core's
maxima, which are the reset values of ``max_size`` and ``frame_size``):

- :func:`write_register_header`: ``ridgeflow_regs.h`` by PeakRDL-cheader, a
  packed ``ridgeflow_t`` struct of the registers (``offsetof(ridgeflow_t,
  status)`` is the byte offset) and ``RIDGEFLOW__<REG>__<FIELD>_bm`` / ``_bp`` /
  ``_bw`` / ``_reset`` macros (mask, bit position, width, reset);
- :func:`write_register_html`: a browsable page (PeakRDL-html), ``index.html``
  in its own folder.

The PeakRDL packages are the project's ``ip`` extra.
"""

from __future__ import annotations

from pathlib import Path

from ridgeflow.sim.errors import InputError

__all__ = ["write_register_header", "write_register_html", "HEADER_NAME"]

HEADER_NAME = "ridgeflow_regs.h"


def _need(module, package):
    try:
        return __import__(module, fromlist=["_"])
    except ImportError:
        raise InputError(f"{package} is not installed (pip install -e \".[ip]\")") from None


def write_register_header(path, max_width=640, max_height=480) -> Path:
    """Write the C header of the register map to ``path``; return it."""
    from ridgeflow.hdl.sensor.register_map import compile_register_map
    cheader = _need("peakrdl_cheader.exporter", "peakrdl-cheader")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    root = compile_register_map(max_width, max_height)
    cheader.CHeaderExporter().export(root.top, str(path), reuse_typedefs=False)
    return path


def write_register_html(out_dir, max_width=640, max_height=480) -> Path:
    """Write the HTML pages of the register map into ``out_dir``; return its index.html."""
    from ridgeflow.hdl.sensor.register_map import compile_register_map
    html = _need("peakrdl_html", "peakrdl-html")
    out_dir = Path(out_dir)
    root = compile_register_map(max_width, max_height)
    # No links to the source file: the page is read without the repository.
    html.HTMLExporter(generate_source_links=False).export(
        root, str(out_dir), title="ridgeflow sensor registers")
    return out_dir / "index.html"
