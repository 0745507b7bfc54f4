"""The measuring scripts of docs/envelope.md reproduce its figures."""

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_camera_envelope_of_the_example_robot(capsys):
    tool = load("camera_envelope")
    cam = ROOT / "examples" / "ground_robot_camera.json"
    assert tool.main([str(cam)]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["s_bottom_px"] == 374.79 and r["bottom_v_px_per_frame_per_mps"] == 42.239
    assert r["max_speed_mps"]["7"] == 0.166
    assert tool.main([str(cam), "--resize", "160x120"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["focal_px"] == 138.56 and r["bottom_v_px_per_frame_per_mps"] == 10.478
    assert r["max_speed_mps"]["2.5"] == 0.239
    # the example is a camera file the obstacle command reads
    from ridgeflow.sim.obstacles import read_camera_file
    camera, d = read_camera_file(cam)
    assert camera.focal_px == 554.26 and (d["width"], d["height"]) == (640, 480)


def test_measure_envelope_rows():
    tool = load("measure_envelope")
    slow = tool.measure("paper", 1.0, "+y", "fine")
    # as the table of docs/envelope.md prints them
    assert f"{slow['epe']:.2f} / {slow['median']:.2f} / {100 * slow['clamped']:.1f}" == \
        "0.01 / 1.00 / 0.0"
    fast = tool.measure("paper", 8.0, "+x", "smooth")
    assert f"{fast['epe']:.2f} / {fast['median']:.2f} / {100 * fast['clamped']:.1f}" == \
        "3.27 / 5.58 / 32.0"
