"""`ridgeflow obstacles --json` on tiny rendered scenes: the obstacles a scene lists are its
instances, and a ratio without a denominator is null."""

import json

import pytest

from ridgeflow.golden.obstacle.scene import scene_params, write_scene


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    root = tmp_path_factory.mktemp("scenes")
    for name in ("far_obstacle", "no_obstacle"):
        write_scene(root / name, scene_params(name, frames=8, width=64, height=48,
                                              supersample=1))
    return root


@pytest.fixture
def cli():
    from ridgeflow.sim.cli import main as cli_module
    added = "ridgeflow.sim.cli.cmd_obstacles" not in cli_module.COMMAND_MODULES
    if added:
        cli_module.COMMAND_MODULES.append("ridgeflow.sim.cli.cmd_obstacles")
    yield cli_module.main
    if added:
        cli_module.COMMAND_MODULES.remove("ridgeflow.sim.cli.cmd_obstacles")


def test_listed_obstacles_are_instances_and_empty_ratios_are_null(cli, scenes, capsys):
    assert cli(["obstacles", str(scenes), "--json", "--quiet"]) == 0
    text = capsys.readouterr().out
    r = json.loads(text)
    far, none = r["per_scene"]["far_obstacle"], r["per_scene"]["no_obstacle"]
    listed = json.loads((scenes / "far_obstacle" / "camera.json").read_text())["obstacles"]
    # the far box is in camera.json's list (and in its masks) but at 64x48 never has the
    # 50 detectable pixels object recall needs: an instance all the same, no track
    assert len(listed) == 1 and far["instances"] == 1 and far["instances_found"] == 0
    assert far["object_frames"] == 0 and far["tracks"] == 0 and far["frames_scored"] == 2
    assert far["object_recall"] is None and far["track_recall"] is None
    assert far["steady_object_recall"] is None and far["detection_delay_frames"] is None
    assert far["recall"] == 0.0                     # its pixels are there, none found
    assert none["instances"] == 0 and none["recall"] is None and none["iou"] is None
    assert none["floor_fp_rate"] == 0.0             # floor pixels scored, none marked
    # nothing detected anywhere: no precision, not 0
    assert r["pixels"]["tp"] + r["pixels"]["fp"] == 0
    assert r["precision"] is None and far["precision"] is None and none["precision"] is None
    assert r["instances"] == 1 and '"precision": null' in text
