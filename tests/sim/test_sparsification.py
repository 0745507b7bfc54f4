"""``ridgeflow sparsification``: the error of the most confident pixels."""

import json
import shutil

import numpy as np
import pytest

from ridgeflow.sim.cli.main import main
from ridgeflow.sim.errors import InputError
from ridgeflow.sim.sequences import BUNDLED
from ridgeflow.sim.sparsification import FRACTIONS, sparsification_curve


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_curve_counts_a_shared_level_with_its_mean_error():
    # 10 pixels: code 9 (errors 1, 2), code 5 (errors 10, 20, 30, 40), code 1 (100 x 4)
    conf = np.array([9, 9, 5, 5, 5, 5, 1, 1, 1, 1])
    err = np.array([1, 2, 10, 20, 30, 40, 100, 100, 100, 100], float)
    r = sparsification_curve(conf, err, err, fractions=(0.1, 0.2, 0.5, 1.0))
    rows = {x["fraction"]: x for x in r["fractions"]}
    assert rows[0.1]["epe_px"] == 1.5 and rows[0.1]["pixels"] == 1   # half of level 9
    assert rows[0.2]["epe_px"] == 1.5 and rows[0.2]["min_confidence"] == 9
    assert rows[0.5]["epe_px"] == pytest.approx((3 + 3 * 25) / 5)
    assert rows[0.5]["min_confidence"] == 5
    assert rows[1.0]["epe_px"] == pytest.approx(err.mean())
    assert rows[0.5]["oracle_epe_px"] == pytest.approx((1 + 2 + 10 + 20 + 30) / 5)
    assert r["half_epe_ratio"] == pytest.approx(rows[0.5]["epe_px"] / err.mean())
    assert r["histogram"][9] == 2 and r["histogram"][1] == 4 and len(r["histogram"]) == 16
    with pytest.raises(InputError, match="no pixel to score"):
        sparsification_curve(np.array([], int), np.array([]), np.array([]))


def test_yosemite_paper_most_confident_half_has_under_half_the_error(capsys):
    r = run_json(capsys, "sparsification", "yosemite", "--config", "paper", "--json")
    assert [x["fraction"] for x in r["fractions"]] == list(FRACTIONS)
    epe = [x["epe_px"] for x in r["fractions"]]
    assert epe == sorted(epe)                       # more pixels, more error
    assert r["half_epe_ratio"] <= 0.5               # measured 0.41
    assert r["fields"] == 1 and r["sky_excluded"] and r["frames"] == ["yos9.tif"]
    assert sum(r["histogram"]) == r["pixels"] and r["histogram"][0] == 0
    for x in r["fractions"]:
        assert x["oracle_epe_px"] <= x["epe_px"]
    # the pixels are those ridgeflow eval scores
    e = run_json(capsys, "eval", "yosemite", "--config", "paper", "--json")
    assert r["pixels"] == round(e["pixels"] * e["density"])


def test_a_scene_directory_pools_its_exact_flow_files(capsys, tmp_path):
    d = tmp_path / "scene"
    shutil.copytree(BUNDLED["yosemite"]["dir"], d)
    (d / "flow").mkdir()
    shutil.copy(d / "yos9_gt.flo", d / "flow" / "yos9.flo")
    r = run_json(capsys, "sparsification", str(d), "--sky", "--json")
    b = run_json(capsys, "sparsification", "yosemite", "--json")
    assert r["frames"] == ["yos9.tif"] and r["fractions"] == b["fractions"]
    assert main(["sparsification", str(d)]) == 0
    out = capsys.readouterr().out
    assert "most confident half / all" in out and "50%" in out


def test_errors(capsys, tmp_path):
    (tmp_path / "empty").mkdir()
    for argv, msg in [
        (["sparsification", str(tmp_path / "empty")], "--gt FILE.flo and --at FRAME"),
        (["sparsification", str(tmp_path / "none")], "no such frame directory"),
        (["sparsification", "yosemite", "--border", "-1"], "--border must be >= 0"),
        (["sparsification", "yosemite", "--config", "nope"], "unknown configuration"),
    ]:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("ridgeflow: error: ") and msg in err and "\n" not in err
