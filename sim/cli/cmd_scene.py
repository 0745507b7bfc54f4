"""``ridgeflow scene``: synthetic ground-vehicle scenes with exact flow and masks.

Writes, per scene, ``frameNNNN.png`` (8-bit grey), ``flow/frameNNNN.flo``
(exact central-difference flow, pixels/frame), ``masks/frameNNNN.png``
(255 = obstacle) and ``camera.json`` (see :mod:`ridgeflow.golden.obstacle.scene`).

Without ``--name`` and without custom options every ready-made scene is
written, one sub-directory of ``--out`` per scene.  ``--name`` writes one
ready-made scene straight into ``--out``; the custom options
(``--height-m``, ``--pitch-deg``, ``--speed``, ``--yaw``, ``--box``) then
override its values (``--box`` replaces its boxes; ``--box -0.5,2,...``
with a negative X too).  Custom options without
``--name`` build a custom scene from the defaults (0.45 m, 12 deg, 0.012
m/frame, no yaw, no boxes) in ``--out``.

``--family NAME`` draws a scene from a family of parameter ranges
(:mod:`ridgeflow.golden.obstacle.families`: reference, geometry, texture,
noise, clutter, empty) with ``--seed`` into ``--out``; ``--seed-set
tuning|held-out`` writes every seed of a set, ``--family all`` every
family, each into ``--out/<family>-<seed>``.  Without ``--frames`` and
``--supersample`` the family's (22 frames, supersample 2) are used.
"""

from __future__ import annotations

import sys
from pathlib import Path

from tqdm import tqdm

from ridgeflow.golden.obstacle.families import (FAMILIES, SEED_SETS, draw_scene, scene_name,
                                                seed_set)
from ridgeflow.golden.obstacle.scene import SCENES, SceneParams, Box, write_scene

from ridgeflow.sim.errors import InputError
from ridgeflow.sim.cli.options import add_command

__all__ = ["add_parser", "run_scene", "parse_box", "scene_jobs"]


def add_parser(sub):
    p = add_command(sub, "scene", __doc__, "render synthetic obstacle scenes with exact flow", None)
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--name", default=None,
                   help=f"one ready-made scene ({', '.join(SCENES)}); default: all")
    p.add_argument("--width", type=int, default=320, help="image width (default 320)")
    p.add_argument("--height", type=int, default=240, help="image height (default 240)")
    p.add_argument("--frames", type=int, default=None, help="frames per scene (default 20; a family's 22)")
    p.add_argument("--seed", type=int, default=0,
                   help="texture seed, or the family's scene seed (default 0)")
    p.add_argument("--supersample", type=int, default=None,
                   help="sub-samples per pixel along each axis (default 4; a family's 2)")
    p.add_argument("--family", default=None,
                   help=f"draw from a scene family ({', '.join(FAMILIES)}, or all)")
    p.add_argument("--seed-set", default=None, choices=tuple(SEED_SETS),
                   help="with --family: every seed of a fixed set, one directory each")
    g = p.add_argument_group("custom scene")
    g.add_argument("--height-m", type=float, default=None, help="camera height, metres")
    g.add_argument("--pitch-deg", type=float, default=None,
                   help="camera pitch, degrees, positive = looking down")
    g.add_argument("--speed", type=float, default=None, help="metres per frame")
    g.add_argument("--yaw", type=float, default=None,
                   help="radians per frame, positive = turning right")
    g.add_argument("--box", action="append", default=None, metavar="X,Z,W,D,H",
                   help="obstacle: centre X (right) and Z (forward), width, depth, "
                        "height in metres; repeatable")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_scene)


def parse_box(text: str) -> Box:
    """Parse ``"X,Z,W,D,H"`` (metres) into a :class:`ridgeflow.golden.obstacle.scene.Box`."""
    parts = text.split(",")
    try:
        if len(parts) != 5:
            raise ValueError
        values = [float(v) for v in parts]
    except ValueError:
        raise InputError(f"--box expects X,Z,W,D,H (five numbers in metres), "
                       f"not {text!r}") from None
    try:
        return Box(*values)
    except ValueError as exc:
        raise InputError(f"--box {text}: {exc}") from None


def family_jobs(args) -> list[tuple[str, Path, SceneParams]]:
    """The jobs of ``--family`` (and ``--seed-set``)."""
    if args.name is not None:
        raise InputError("give --name or --family, not both")
    custom = [o for o in ("height_m", "pitch_deg", "speed", "yaw", "box")
              if getattr(args, o) is not None]
    if custom:
        raise InputError(f"--family draws its own scene parameters; drop "
                         f"--{custom[0].replace('_', '-')}")
    if args.family != "all" and args.family not in FAMILIES:
        raise InputError(f"unknown scene family {args.family!r}; choose from "
                         f"{', '.join(FAMILIES)}, all")
    families = list(FAMILIES) if args.family == "all" else [args.family]
    out = Path(args.out)
    seeds = {f: seed_set(args.seed_set, f) if args.seed_set is not None else (args.seed,)
             for f in families}
    many = sum(len(v) for v in seeds.values()) > 1
    jobs = []
    try:
        for fam in families:
            for seed in seeds[fam]:
                p = draw_scene(fam, seed, width=args.width, height=args.height,
                               frames=args.frames, supersample=args.supersample)
                name = scene_name(fam, seed)
                jobs.append((name, out / name if many else out, p))
    except ValueError as exc:
        raise InputError(str(exc)) from None
    return jobs


def scene_jobs(args) -> list[tuple[str, Path, SceneParams]]:
    """The ``(name, directory, params)`` to write for parsed arguments."""
    if args.family is not None:
        return family_jobs(args)
    if args.seed_set is not None:
        raise InputError("--seed-set needs --family")
    common = {"width": args.width, "height": args.height, "seed": args.seed,
              "supersample": 4 if args.supersample is None else args.supersample}
    if args.frames is not None:
        common["frames"] = args.frames
    custom = {}
    for key, attr in (("height_m", "height_m"), ("pitch_deg", "pitch_deg"),
                      ("speed", "speed"), ("yaw", "yaw")):
        if getattr(args, attr) is not None:
            custom[key] = getattr(args, attr)
    if args.box is not None:
        custom["boxes"] = tuple(parse_box(b) for b in args.box)
    out = Path(args.out)
    try:
        if args.name is not None:
            if args.name not in SCENES:
                raise InputError(f"unknown scene {args.name!r}; choose from {', '.join(SCENES)}")
            return [(args.name, out, SCENES[args.name].replace(**common, **custom))]
        if custom:
            return [("custom", out, SceneParams(**common, **custom))]
        return [(name, out / name, base.replace(**common)) for name, base in SCENES.items()]
    except ValueError as exc:
        raise InputError(str(exc)) from None


def run_scene(args):
    jobs = scene_jobs(args)
    total = 0
    for name, directory, params in jobs:
        def progress(it, n, name=name):
            return tqdm(it, total=n, desc=name, unit="frame", file=sys.stderr,
                        disable=args.quiet)
        try:
            write_scene(directory, params, progress=progress)
        except OSError as exc:
            where = exc.filename or directory
            raise InputError(f"cannot write scene {name} to {where}: "
                             f"{exc.strerror or exc}") from None
        total += params.frames
    what = f"{len(jobs)} scenes" if len(jobs) > 1 else f"scene {jobs[0][0]}"
    if args.family is not None:
        what += f" of {'every family' if args.family == 'all' else 'family ' + args.family}"
    print(f"wrote {what} ({total} frames, {args.width}x{args.height}) to {args.out}")
