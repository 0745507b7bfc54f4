"""The command line: published accuracy on Yosemite, outputs, error paths."""

import json
import shutil

import cv2
import numpy as np
import pytest

from ridgeflow.golden.io.flo import read_flo, write_flo
from ridgeflow.sim.cli.main import main
from ridgeflow.sim.sequences import BUNDLED


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def fail(capsys, *argv):
    assert main(list(argv)) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ridgeflow: error: ") and "\n" not in err
    return err


@pytest.fixture(scope="module")
def yosemite_scores():
    from ridgeflow.sim.evaluation import evaluate
    return {(m, c): evaluate("yosemite", model=m, config=c)
            for m in ("fixed", "float") for c in ("paper", "algorithm1")}


def test_paper_fixed_reproduces_published_accuracy(yosemite_scores):
    r = yosemite_scores["fixed", "paper"]
    assert r["aae_deg"] <= 7.0                      # published: 6.7
    gt = read_flo(BUNDLED["yosemite"]["gt"])
    sky = (gt[..., 0] == 2) & (gt[..., 1] == 0)
    assert np.count_nonzero(sky) == 20721
    assert r["pixels"] == np.count_nonzero(~sky[8:-8, 8:-8])
    assert r["density"] > 0.95
    assert r["frames_used"] == [f"yos{i}.tif" for i in range(6, 13)]


def test_float_within_0_3_deg_of_fixed(yosemite_scores):
    assert abs(yosemite_scores["float", "paper"]["aae_deg"]
               - yosemite_scores["fixed", "paper"]["aae_deg"]) <= 0.3


def test_algorithm1_between_10_and_13_deg_on_5_frames(yosemite_scores):
    r = yosemite_scores["fixed", "algorithm1"]
    assert 10.0 <= r["aae_deg"] <= 13.0
    assert r["frames_used"] == [f"yos{i}.tif" for i in range(7, 12)]


def test_eval_json_keys(capsys):
    r = run_json(capsys, "eval", "yosemite", "--model", "fixed", "--config", "paper", "--json")
    for k in ("aae_deg", "aae_std_deg", "epe_px", "density", "pixels", "model", "config"):
        assert k in r
    assert r["model"] == "fixed" and r["config"] == "paper" and 0.9 < r["density"] <= 1


@pytest.fixture
def yos_copy(tmp_path):
    d = tmp_path / "yos"
    shutil.copytree(BUNDLED["yosemite"]["dir"], d)
    return d


def test_eval_directory_with_gt_matches_bundled_protocol_without_sky(capsys, yos_copy):
    r = run_json(capsys, "eval", str(yos_copy), "--gt", str(yos_copy / "yos9_gt.flo"),
                 "--at", "yos9.tif", "--json")
    s = run_json(capsys, "eval", str(yos_copy), "--gt", str(yos_copy / "yos9_gt.flo"),
                 "--at", "yos9.tif", "--sky", "--json")
    b = run_json(capsys, "eval", "yosemite", "--json")
    assert s["aae_deg"] == b["aae_deg"] and s["pixels"] == b["pixels"]
    assert r["pixels"] > s["pixels"]


def test_eval_excludes_unknown_ground_truth(capsys, yos_copy):
    gt = read_flo(yos_copy / "yos9_gt.flo")
    gt[100:110, 100:110] = 1e10
    write_flo(yos_copy / "gt2.flo", gt)
    a = run_json(capsys, "eval", str(yos_copy), "--gt", str(yos_copy / "yos9_gt.flo"),
                 "--at", "yos9.tif", "--json")
    b = run_json(capsys, "eval", str(yos_copy), "--gt", str(yos_copy / "gt2.flo"),
                 "--at", "yos9.tif", "--json")
    assert a["pixels"] - b["pixels"] == 100


def test_error_unknown_configuration(capsys):
    assert "unknown configuration 'nope'" in fail(capsys, "eval", "yosemite", "--config", "nope")


def test_error_missing_directory(capsys, tmp_path):
    err = fail(capsys, "flow", str(tmp_path / "nothing"), "--out", str(tmp_path / "o"))
    assert "nothing" in err


def test_error_unreadable_frame(capsys, yos_copy):
    (yos_copy / "yos7.tif").write_bytes(b"not a tiff")
    err = fail(capsys, "eval", str(yos_copy), "--gt", str(yos_copy / "yos9_gt.flo"),
               "--at", "yos9.tif")
    assert "cannot read image" in err and "yos7.tif" in err


def test_error_frames_of_different_sizes(capsys, yos_copy):
    img = cv2.imread(str(yos_copy / "yos8.tif"), 0)
    cv2.imwrite(str(yos_copy / "yos8.tif"), img[:-2])
    err = fail(capsys, "flow", str(yos_copy), "--out", str(yos_copy.parent / "o"))
    assert "yos8.tif is 316x250, expected 316x252" in err


def test_error_too_few_frames(capsys, tmp_path):
    d = tmp_path / "few"
    d.mkdir()
    for i in range(4):
        cv2.imwrite(str(d / f"f{i}.png"), np.zeros((20, 20), np.uint8))
    err = fail(capsys, "flow", str(d), "--out", str(tmp_path / "o"))
    assert "needs at least 7 frames, got 4" in err


def test_error_not_enough_frames_around_at(capsys, yos_copy):
    err = fail(capsys, "eval", str(yos_copy), "--gt", str(yos_copy / "yos9_gt.flo"),
               "--at", "yos3.tif")
    assert "needs 3 frames on each side of yos3.tif" in err


def test_error_ground_truth_wrong_size(capsys, yos_copy):
    write_flo(yos_copy / "small.flo", np.zeros((10, 12, 2), np.float32))
    err = fail(capsys, "eval", str(yos_copy), "--gt", str(yos_copy / "small.flo"),
               "--at", "yos9.tif")
    assert "is 12x10 but the frames are 316x252" in err


def test_error_unknown_frame_and_missing_gt(capsys, yos_copy):
    assert "is not among" in fail(capsys, "eval", str(yos_copy), "--gt",
                                  str(yos_copy / "yos9_gt.flo"), "--at", "yos99.tif")
    assert "--gt FILE.flo and --at FRAME are required" in fail(capsys, "eval", str(yos_copy))
    assert "bad.flo" in fail(capsys, "eval", str(yos_copy), "--gt", str(yos_copy / "bad.flo"),
                             "--at", "yos9.tif")


def test_flow_writes_flo_and_png_per_output_frame(capsys, tmp_path):
    src = BUNDLED["translating_tree"]["dir"]
    d = tmp_path / "tree"
    d.mkdir()
    for p in sorted(src.glob("*.pgm"))[:9]:
        shutil.copy(p, d / p.name)
    out = tmp_path / "out"
    assert main(["flow", str(d), "--out", str(out), "--quiet"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted([f"ImgFrame0000{i}.{e}" for i in range(3, 6) for e in ("flo", "png")])
    flow = read_flo(out / "ImgFrame00004.flo")
    inner = flow[20:-20, 20:-20]
    assert 1.6 < np.median(inner[..., 0]) < 2.4 and abs(np.median(inner[..., 1])) < 0.2


def test_flow_accepts_a_video_file(capsys, tmp_path):
    src = sorted(BUNDLED["translating_tree"]["dir"].glob("*.pgm"))[:8]
    video = tmp_path / "tree.avi"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (150, 150), False)
    for p in src:
        w.write(cv2.imread(str(p), 0))
    w.release()
    out = tmp_path / "vout"
    assert main(["flow", str(video), "--out", str(out), "--quiet"]) == 0
    assert (out / "tree_00003.flo").exists() and (out / "tree_00004.png").exists()


@pytest.mark.skipif(not all(shutil.which(t) for t in ("verilator", "g++", "make")),
                    reason="verilator, g++ or make missing")
def test_demo_with_hardware_pictures_the_integer_models_flow(capsys, tmp_path, yosemite_scores):
    """``ridgeflow demo --hardware`` for one configuration: its scores are eval's, and the
    Verilator picture is the integer model's picture pixel for pixel (bit-exact flow)."""
    out = tmp_path / "demo"
    assert main(["demo", "--config", "paper", "--hardware", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "paper        hardware (Verilator): bit-exact with the integer model" in text
    scores = json.loads((out / "scores.json").read_text())
    assert [(s["config"], s["model"]) for s in scores] == [("paper", "fixed"), ("paper", "float")]
    for s in scores:
        assert s["aae_deg"] == yosemite_scores[s["model"], "paper"]["aae_deg"]
    fixed = cv2.imread(str(out / "yos9_paper_fixed.png"))
    hardware = cv2.imread(str(out / "yos9_paper_hardware.png"))
    truth = cv2.imread(str(out / "yos9_ground_truth.png"))
    both = cv2.imread(str(out / "yos9_paper_hardware_vs_truth.png"))
    assert fixed.shape == hardware.shape == truth.shape == (252, 316, 3)
    assert (hardware == fixed).all()
    assert both.shape == (252, 2 * 316 + 8, 3)
    assert (both[:, :316] == hardware).all() and (both[:, 316 + 8:] == truth).all()
    assert read_flo(out / "yos9_paper_fixed.flo").shape == (252, 316, 2)
    assert not (out / "yos9_improved_fixed.png").exists()      # --config: that one only
