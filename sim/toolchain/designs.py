"""The designs the toolchain drivers build: a stage top, the sensor, the obstacle pipeline.

``ridgeflow synth`` (and the other drivers) name what to build by a stage:

- ``der``, ``ofc``, ``flow``: a stage top (:func:`ridgeflow.hdl.flow.stage_tops.build_stage`),
  with its frame store on chip or (``der``, ``ofc``) outside it;
- ``sensor``: the whole sensor (:func:`ridgeflow.hdl.sensor.core.build_sensor`: both
  pipelines, the obstacle pipeline unless left out, the AXI4 frame stores, the registers);
- ``obstacles``: the obstacle pipeline alone (:class:`ridgeflow.hdl.obstacle.top.ObstacleTop`),
  its temporal vote's history on chip (the default) or, with store ``external``, outside it
  behind the ``hist_o`` / ``hist_i`` streams, as the sensor has it (its history frames in
  the AXI4 store): what fits a large frame;
- ``der+ofc``: ``der`` and ``ofc`` built separately with their stores outside, what a
  640x480 system needs (its frames live in external memory); their reports are added.

The obstacle pipeline is calibrated for one camera, which the hardware takes as a
parameter: :func:`load_camera` reads a ``camera.json`` or gives the ready-made scenes'
camera (:func:`ridgeflow.golden.obstacle.scene.default_camera`), :func:`sensor_camera`
also passes a :class:`~ridgeflow.golden.obstacle.model.Camera` or ``None`` through.
Bad parameters raise :class:`ridgeflow.sim.errors.InputError` with the message a user sees.

Not every configuration has hardware: :func:`require_hardware` is the one rule of
which stages ``hdl/`` builds for a configuration, and every command that elaborates
hardware (``export``, ``synth``, ``pnr``, ``build``, ``package``, ``sim``, ``bench
sim`` and ``--model hdl``) asks it first.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ridgeflow.sim.errors import InputError

__all__ = ["STAGES", "HARDWARE", "hardware_stages", "require_hardware", "design_parts",
           "load_camera", "sensor_camera", "build_design", "build_parts", "combine_parts",
           "Part", "bench_camera"]

#: Everything a driver can build, by the name the command line uses.
STAGES = ("der", "ofc", "flow", "sensor", "der+ofc", "obstacles")


#: What ``hdl/`` builds of a configuration whose DER smooths the raw frames over time
#: (``frame_smoothing_taps`` other than ``(1,)``) or whose derivatives are wider than
#: signed bytes (``derivative_limit`` over 127): the stage tops, and what they lack.
HARDWARE = {
    "stages": ("der", "ofc", "flow"),
    "supports": "frame smoothing in DER and derivatives over 8 bits in the stage tops "
                "only (--stage der, ofc, der+ofc, flow); the sensor's frame stores hold "
                "4 raw frames and derivative sets of signed bytes (derivative_limit <= "
                "127), without frame smoothing (frame_smoothing_taps (1,))",
}


def _byte_derivatives_without_smoothing(cfg) -> bool:
    return tuple(cfg.frame_smoothing_taps) == (1,) and cfg.derivative_limit <= 127


def hardware_stages(cfg) -> tuple[str, ...]:
    """The stages (of :data:`STAGES`) that ``hdl/`` builds for ``cfg``."""
    if _byte_derivatives_without_smoothing(cfg):
        return STAGES
    built = HARDWARE["stages"]
    return tuple(s for s in STAGES if s == "obstacles" or s in built
                 or (s == "der+ofc" and "der" in built and "ofc" in built))


def require_hardware(cfg, stage):
    """:class:`InputError` unless ``hdl/`` builds ``stage`` (of :data:`STAGES`) of the
    configuration ``cfg``: the one check of every command that elaborates hardware."""
    if stage not in STAGES:
        raise InputError(f"unknown stage {stage!r} (known: {', '.join(STAGES)})")
    if stage in hardware_stages(cfg):
        return
    raise InputError(f"configuration {cfg.name!r} has no hardware for --stage {stage}: "
                     f"hdl/ builds {HARDWARE['supports']}")


def design_parts(stage, store=None) -> list[tuple[str, str, str | None]]:
    """``[(part name, stage, store)]`` to build for ``stage`` (``store`` None: the
    stage's default, external for der / ofc, on chip for flow and for the obstacle
    pipeline's history)."""
    if stage not in STAGES:
        raise InputError(f"unknown stage {stage!r} (known: {', '.join(STAGES)})")
    if stage == "sensor":
        if store is not None:
            raise InputError("--store applies to der / ofc / flow / obstacles, not to the "
                             "sensor (its stores are external)")
        return [(stage, stage, None)]
    if stage == "obstacles":
        return [(stage, stage, None if store == "onchip" else store)]
    if stage == "flow":
        if store == "external":
            raise InputError("the flow stage has its derivative store inside; use "
                             "--stage der+ofc (or der / ofc) with --store external")
        return [("flow", "flow", "onchip")]
    store = store or "external"
    if stage == "der+ofc":
        return [("der", "der", store), ("ofc", "ofc", store)]
    return [(stage, stage, store)]


def load_camera(path, width, height):
    """The obstacle pipeline's camera: ``path`` (a camera.json) or, when None, the
    default camera at ``width`` x ``height``."""
    from ridgeflow.golden.obstacle.model import Camera
    from ridgeflow.golden.obstacle.scene import default_camera
    if path is None:
        return default_camera(width, height)
    try:
        return Camera.from_json(path)
    except (OSError, ValueError) as exc:
        raise InputError(f"bad camera parameters {path}: {exc}") from None


def sensor_camera(camera, width, height):
    """The camera to give the sensor's hardware: ``"default"`` -> the ready-made scenes'
    camera at ``width`` x ``height``; a path -> its camera.json (:func:`load_camera`);
    a :class:`~ridgeflow.golden.obstacle.model.Camera` or ``None`` (no obstacle
    pipeline) as they are."""
    from ridgeflow.golden.obstacle.model import Camera
    if camera is None or isinstance(camera, Camera):
        return camera
    return load_camera(None if camera == "default" else camera, width, height)


def build_design(stage, store, cfg, width, height, camera=None, obstacles=True,
                 data_width=256):
    """The elaboratable of one part (a ``stage`` of :func:`design_parts`, not der+ofc).

    ``camera`` is a path or None (see :func:`load_camera`); ``obstacles`` and
    ``data_width`` apply to the sensor; ``store`` ``"external"`` gives the obstacle
    pipeline its history outside (any other value: on chip).
    """
    if width < 1 or height < 1:
        raise InputError(f"frame size must be positive, not {width}x{height}")
    require_hardware(cfg, stage)
    try:
        if stage in ("sensor", "obstacles"):
            cam = load_camera(camera, width, height) if obstacles or stage == "obstacles" \
                else None
            if stage == "obstacles":
                from ridgeflow.hdl.obstacle.top import ObstacleTop
                return ObstacleTop(cam, width, height,
                                   history="external" if store == "external" else "onchip")
            from ridgeflow.hdl.sensor.core import build_sensor
            return build_sensor(cfg, width, height, data_width=data_width, camera=cam)
        from ridgeflow.hdl.flow.stage_tops import build_stage
        return build_stage(stage, cfg, width, height, store=store)
    except InputError:
        raise
    except ValueError as exc:
        raise InputError(str(exc)) from None


@dataclass
class Part:
    """One part of a stage, built: its ``name``, ``store``, elaboratable ``top``, the
    ``info`` a report keeps (stage, store, config, size; data width and obstacles for
    the sensor), its ``label`` in a report and its output directory ``out_dir``."""

    name: str
    store: str | None
    top: object
    info: dict
    label: str
    out_dir: Path


def build_parts(stage, store, cfg, width, height, out_dir, camera=None, obstacles=True,
                data_width=256) -> list[Part]:
    """Every part of ``stage`` (:func:`design_parts`) built (:func:`build_design`), each
    with its directory: ``out_dir`` for a single part, ``out_dir/<part>`` for several.
    What ``ridgeflow synth`` and ``ridgeflow pnr`` run their tool on."""
    parts = design_parts(stage, store)
    out = Path(out_dir)
    built = []
    for name, pstage, pstore in parts:
        top = build_design(pstage, pstore, cfg, width, height, camera, obstacles, data_width)
        info = {"stage": pstage, "store": pstore, "config": cfg.name,
                "max_width": width, "max_height": height}
        if pstage == "sensor":
            info.update(data_width=data_width, obstacles=obstacles)
        what = "history" if pstage == "obstacles" else "store"
        built.append(Part(name, pstore, top, info,
                          f"{name} ({pstore} {what})" if pstore else name,
                          out / name if len(parts) > 1 else out))
    return built


def combine_parts(stage, parts: list[Part], reports: list[dict], combine) -> dict:
    """One report for ``stage`` from the ``reports`` of its ``parts`` (labelled in
    place): the only one, or ``combine(reports, label)`` with ``part_reports``."""
    for part, rep in zip(parts, reports):
        rep["label"] = part.label
    if len(reports) == 1:
        return reports[0]
    result = combine(reports, f"{stage} ({parts[0].store} stores)")
    result["part_reports"] = reports
    return result


def bench_camera(camera, width, height, bench_width, bench_height):
    """The obstacle pipeline's camera for frames of ``bench_width x bench_height``: the
    same optics as ``camera`` (a :class:`~ridgeflow.golden.obstacle.model.Camera` for
    ``width x height`` frames, or None: no obstacle pipeline) on a smaller image.

    The principal point keeps its place in the frame (pixel-centre coordinates:
    ``(c + 0.5) * scale - 0.5``), the focal length scales with the height (the ground
    model's rows), the camera's height and pitch stay.
    """
    import dataclasses
    if camera is None:
        return None
    sx, sy = bench_width / width, bench_height / height
    return dataclasses.replace(camera, focal_px=camera.focal_px * sy,
                               cx=(camera.cx + 0.5) * sx - 0.5,
                               cy=(camera.cy + 0.5) * sy - 0.5)
