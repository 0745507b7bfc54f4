"""Options that several sub-commands share."""

from __future__ import annotations

import re
import textwrap

from ridgeflow.sim.flow_source import BACKEND_CHOICES, MODEL_CHOICES

__all__ = ["add_model_arguments", "add_command", "plain"]


def add_model_arguments(parser, hdl=True):
    """The --model/--config/--backend options shared by eval, flow and obstacles."""
    parser.add_argument("--model", default="fixed", choices=MODEL_CHOICES if hdl
                        else MODEL_CHOICES[:2],
                        help="flow source: float or fixed golden model, or the "
                             "simulated hardware (default: fixed)")
    parser.add_argument("--config", default="paper",
                        help="algorithm configuration (default: paper)")
    if hdl:
        parser.add_argument("--backend", default="pysim", choices=BACKEND_CHOICES,
                            help="simulator for --model hdl (default: pysim)")


_ROLE = re.compile(r":(?:func|mod|class|meth|data|attr):`~?([\w.]+)`")


def plain(text: str) -> str:
    """``text`` (a numpydoc/RST docstring) as plain text for ``--help``: ````x```` ->
    ``x``, ``:func:`a.b.c``` -> ``a.b.c``, paragraphs kept, each re-wrapped."""
    text = _ROLE.sub(lambda m: m.group(1), text)
    text = text.replace("``", "")
    paragraphs = [" ".join(p.split()) if not p.lstrip().startswith("-") else
                  "\n".join(" ".join(ln.split()) for ln in p.splitlines())
                  for p in text.strip().split("\n\n")]
    return "\n\n".join(textwrap.fill(p, 88) if "\n" not in p else p for p in paragraphs)


def add_command(sub, name, module_doc, help_text, library_doc=None):
    """Register sub-command ``name``: ``help_text`` in ``ridgeflow --help``; its own
    ``--help`` shows the first paragraph of ``module_doc`` and the library module's
    docstring (``library_doc``) after it, as plain text."""
    import argparse
    description = plain(module_doc.split("\n\n")[0])
    if library_doc:
        body = library_doc.split("\n\n", 1)
        if len(body) > 1:
            description += "\n\n" + plain(body[1])
    return sub.add_parser(name, help=help_text, description=description,
                          formatter_class=argparse.RawDescriptionHelpFormatter)
