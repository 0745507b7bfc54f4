"""Options that several sub-commands share."""

from __future__ import annotations

import re
import textwrap

from ridgeflow.sim.flow_source import BACKEND_CHOICES, MODEL_CHOICES

__all__ = ["add_model_arguments", "add_command", "plain", "check_range", "check_data_width",
           "check_camera_file", "check_frame_side", "AXI_DATA_WIDTHS",
           "add_scene_set_arguments", "scene_set_options"]

#: The AXI4 data widths of the sensor's frame stores.
AXI_DATA_WIDTHS = (64, 128, 256, 512)


def check_range(option, value, low=None, high=None, low_open=False, unit=""):
    """:class:`~ridgeflow.sim.errors.InputError` unless ``low <= value <= high``
    (``low < value`` with ``low_open``; None: no bound; NaN never passes); None values
    (an option not given) pass.  The message names the option, e.g. ``--timeout must be
    a number > 0, not -1``."""
    import math
    from ridgeflow.sim.errors import InputError
    if value is None:
        return
    ok = not (isinstance(value, float) and math.isnan(value))
    if low is not None:
        ok = ok and (value > low if low_open else value >= low)
    if high is not None:
        ok = ok and value <= high
    if not ok:
        if low is not None and high is not None:
            want = f"in {'(' if low_open else '['}{low:g}, {high:g}]"
        elif low is not None:
            want = f"{'>' if low_open else '>='} {low:g}"
        else:
            want = f"<= {high:g}"
        kind = "an integer" if isinstance(value, int) else "a number"
        raise InputError(f"{option} must be {kind} {want}{unit}, not {value:g}")


def check_frame_side(width, height, options=("--width", "--height")):
    """:class:`~ridgeflow.sim.errors.InputError` unless the hardware's frame size
    ``width`` x ``height`` (None: not given) is at most the line buffers' depth,
    :data:`ridgeflow.hdl.stream.line_buffer.MAX_WIDTH_LIMIT`, each way (at least 1 is
    each command's own check)."""
    from ridgeflow.hdl.stream.line_buffer import MAX_WIDTH_LIMIT
    from ridgeflow.sim.errors import InputError
    for option, value in zip(options, (width, height)):
        if value is not None and value > MAX_WIDTH_LIMIT:
            raise InputError(f"{option} {value} is larger than the hardware's largest frame "
                             f"side, {MAX_WIDTH_LIMIT} (the depth of its line buffers)")


def check_data_width(value, option="--data-width"):
    """:class:`~ridgeflow.sim.errors.InputError` unless ``value`` (when given) is one of
    :data:`AXI_DATA_WIDTHS`."""
    from ridgeflow.sim.errors import InputError
    if value is not None and value not in AXI_DATA_WIDTHS:
        raise InputError(f"{option} must be {', '.join(map(str, AXI_DATA_WIDTHS[:-1]))} or "
                         f"{AXI_DATA_WIDTHS[-1]}, not {value}")


def check_camera_file(path, width, height):
    """A ``--camera`` file for frames of ``width`` x ``height``: every field checked
    (:func:`ridgeflow.sim.obstacles.read_camera_file`), its ``width`` / ``height`` when
    given equal to the frames', its principal point near the image
    (:func:`ridgeflow.sim.obstacles.check_principal_point`); None passes."""
    if path is None:
        return
    from ridgeflow.sim.errors import InputError
    from ridgeflow.sim.obstacles import check_principal_point, read_camera_file
    camera, d = read_camera_file(path)
    if "width" in d and "height" in d and (d["width"], d["height"]) != (width, height):
        raise InputError(f"the camera parameters in {path} are for {d['width']}x{d['height']} "
                         f"images, the core's frames are {width}x{height}")
    check_principal_point(camera, width, height, path)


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


def add_scene_set_arguments(parser, default_seed_set, default_frames):
    """The options that pick the drawn scenes of a bench (``flow-bench``,
    ``obstacle-bench``): ``--seed-set``, ``--seeds``, ``--family``, ``--cache``,
    ``--size``, ``--frames``, ``--supersample``; :func:`scene_set_options` checks them."""
    from ridgeflow.golden.obstacle.families import FAMILIES, SEED_SETS
    parser.add_argument("--seed-set", default=default_seed_set, choices=tuple(SEED_SETS),
                        help=f"which seeds (default {default_seed_set})")
    parser.add_argument("--seeds", default=None, metavar="N,N,...",
                        help="only these seeds of the set")
    parser.add_argument("--family", action="append", default=None, choices=tuple(FAMILIES),
                        help="only these families (repeatable; default all)")
    parser.add_argument("--cache", default=None,
                        help="rendered scenes and flow fields, shared by the benches "
                             "(default $RIDGEFLOW_CACHE_DIR/obstacle-bench, else "
                             "build/obstacle-bench)")
    parser.add_argument("--size", default="320x240", metavar="WxH",
                        help="frame size of the drawn scenes (default 320x240)")
    parser.add_argument("--frames", type=int, default=None,
                        help=f"frames per scene (default: the family's, {default_frames})")
    parser.add_argument("--supersample", type=int, default=None,
                        help="sub-samples per pixel (default: the family's, 2)")


def scene_set_options(args) -> tuple[list[int] | None, tuple[int, int]]:
    """``(seeds, (width, height))`` of :func:`add_scene_set_arguments`' options, each
    checked (:class:`~ridgeflow.sim.errors.InputError` names a bad one)."""
    from ridgeflow.golden.obstacle.families import seed_set
    from ridgeflow.sim.errors import InputError
    seeds = None
    if args.seeds is not None:
        try:
            seeds = [int(s) for s in args.seeds.split(",")]
        except ValueError:
            raise InputError(f"--seeds expects integers separated by commas, not "
                             f"{args.seeds!r}") from None
        allowed = seed_set(args.seed_set)
        bad = [s for s in seeds if s not in allowed]
        if bad:
            raise InputError(f"seed {bad[0]} is not in the {args.seed_set} set "
                             f"({allowed[0]}..{allowed[-1]})")
    check_range("--supersample", args.supersample, 1, 8)
    w, sep, h = args.size.lower().partition("x")
    if not sep or not w.isdigit() or not h.isdigit() or int(w) < 16 or int(h) < 16:
        raise InputError(f"--size expects WxH (each at least 16), not {args.size!r}")
    return seeds, (int(w), int(h))
