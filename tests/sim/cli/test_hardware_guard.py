"""Every command that elaborates hardware refuses a configuration whose hardware
``hdl/`` does not build, with one line ``ridgeflow: error: ...`` and exit status 2,
before any work: the sensor of ``lownoise`` (frame smoothing in DER, 11-bit
derivatives); its stage tops are built."""

from __future__ import annotations

import pytest

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.sim.cli.main import main
from ridgeflow.sim.errors import InputError
from ridgeflow.sim.toolchain import designs
from ridgeflow.sim.toolchain.designs import STAGES, hardware_stages, require_hardware

LOW = CONFIGS["lownoise"]


def _run(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:          # argparse's own errors
        rc = exc.code
    captured = capsys.readouterr()
    return rc, [ln for ln in captured.err.splitlines() if ln.strip()]


def _refusal(stage):
    return (f"ridgeflow: error: configuration 'lownoise' has no hardware for --stage "
            f"{stage}: hdl/ builds ")


#: (command line, the stage it is refused as, the stage tops ``hdl/`` is taken to build
#: for ``lownoise``: None for what it does build, the stage tops but not the sensor;
#: ``("der",)`` shows that the commands on the flow core ask the same rule).
#: ``{out}`` is a folder that must stay unwritten.
COMMANDS = [
    (["export", "--stage", "sensor", "--width", "32", "--height", "16", "--out", "{out}"],
     "sensor", None),
    (["export", "--stage", "flow", "--width", "32", "--height", "16", "--out", "{out}"],
     "flow", ("der",)),
    (["synth", "--stage", "sensor", "--width", "32", "--height", "16", "--out", "{out}"],
     "sensor", None),
    (["synth", "--stage", "der+ofc", "--width", "32", "--height", "16", "--out", "{out}"],
     "der+ofc", ("der",)),
    (["pnr", "--stage", "sensor", "--width", "32", "--height", "16", "--out", "{out}"],
     "sensor", None),
    (["pnr", "--stage", "flow", "--width", "32", "--height", "16", "--out", "{out}"],
     "flow", ("der",)),
    (["build", "--device", "xc4vfx60", "--width", "32", "--height", "16", "--out", "{out}"],
     "sensor", None),
    (["build", "--board", "ulx3s-85f", "--plan-only", "--out", "{out}"], "sensor", None),
    (["package", "--out", "{out}", "--width", "32", "--height", "24", "--tb-frames", "0"],
     "sensor", None),
    (["sim", "yosemite", "--stage", "sensor", "--backend", "verilator", "--crop", "32x24",
      "--quiet"], "sensor", None),
    (["sim", "yosemite", "--stage", "flow", "--crop", "32x24", "--quiet", "--out", "{out}"],
     "flow", ("der",)),
    (["sim", "yosemite", "--stage", "ofc", "--crop", "32x24", "--quiet", "--out", "{out}"],
     "ofc", ("der",)),
    (["flow", "yosemite", "--model", "hdl", "--out", "{out}", "--quiet"], "flow", ("der",)),
    (["eval", "yosemite", "--model", "hdl"], "flow", ("der",)),
    (["obstacles", "{scene}", "--model", "hdl", "--out", "{out}", "--quiet"], "flow",
     ("der",)),
    (["bench", "sim", "--stage", "flow"], "flow", ("der",)),
]


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """A small ready-made scene (frames and camera.json) for ``obstacles``."""
    from ridgeflow.golden.obstacle.scene import SceneParams, write_scene
    out = tmp_path_factory.mktemp("scene")
    write_scene(out, SceneParams(width=48, height=32, frames=10))
    return out


@pytest.mark.parametrize("argv, stage, built", COMMANDS,
                         ids=[" ".join(a[:3]) + ("" if b is None else " (der only)")
                              for a, _, b in COMMANDS])
def test_commands_refuse_lownoise(argv, stage, built, tmp_path, capsys, request,
                                  monkeypatch):
    if built is not None:
        monkeypatch.setitem(designs.HARDWARE, "stages", built)
    out = tmp_path / "out"
    fill = {"out": str(out)}
    if "{scene}" in argv:
        fill["scene"] = str(request.getfixturevalue("scene"))
    rc, err = _run([a.format(**fill) for a in argv] + ["--config", "lownoise"], capsys)
    assert rc == 2 and len(err) == 1, err
    assert err[0].startswith(_refusal(stage)), err[0]
    assert "frame smoothing" in err[0]
    assert not out.exists()


def test_the_rule():
    for name in ("paper", "algorithm1", "improved"):
        assert hardware_stages(CONFIGS[name]) == STAGES
        for stage in STAGES:
            require_hardware(CONFIGS[name], stage)
    assert hardware_stages(LOW) == ("der", "ofc", "flow", "der+ofc", "obstacles")
    for stage in ("der", "ofc", "flow"):
        require_hardware(LOW, stage)
    with pytest.raises(InputError, match=r"^configuration 'lownoise' has no hardware for "
                                         r"--stage sensor: hdl/ builds "):
        require_hardware(LOW, "sensor")
    with pytest.raises(InputError, match=r"^unknown stage 'dre' \(known: der, "):
        require_hardware(CONFIGS["paper"], "dre")
    # frame smoothing alone, with byte derivatives, has no sensor either
    smooth = CONFIGS["improved"].with_(name="smooth", frame_smoothing_taps=(1, 2, 1))
    assert "sensor" not in hardware_stages(smooth) and "flow" in hardware_stages(smooth)


def test_der_of_lownoise_is_built(tmp_path, capsys):
    out = tmp_path / "v"
    rc, err = _run(["export", "--stage", "der", "--config", "lownoise", "--width", "16",
                    "--height", "8", "--out", str(out)], capsys)
    assert rc == 0 and err == [] and (out / "ridgeflow_der.v").exists()
    rc, err = _run(["sim", "yosemite", "--stage", "der", "--config", "lownoise", "--crop",
                    "12x8", "--frames", "0:10", "--quiet", "--stall", "0.2", "--json"], capsys)
    assert rc == 0 and err == []


def test_ofc_of_lownoise_needs_a_whole_derivative_window(capsys):
    rc, err = _run(["sim", "yosemite", "--stage", "ofc", "--config", "lownoise", "--crop",
                    "32x24", "--frames", "0:8", "--quiet"], capsys)
    assert rc == 2 and err == ["ridgeflow: error: stage ofc of 'lownoise' needs at least 9 "
                               "frames for one output, got 8"]
