"""ridgeflow flow-bench: the JSON it prints, its figures against hand computations, the
bytes per pixel at the memory port, and its errors (tiny scenes)."""

import json

import numpy as np
import pytest

from ridgeflow.golden.flow.config import CONFIGS
from ridgeflow.golden.flow.memory_traffic import derivative_set_bytes, memory_port_bytes
from ridgeflow.golden.obstacle.scene import LABEL_BOX0, LABEL_FLOOR, LABEL_SKY
from ridgeflow.sim.cli import main as cli_module
from ridgeflow.sim.errors import InputError
from ridgeflow.sim.flow_bench import (CLASSES, ErrorPool, field_errors, flow_benchmark,
                                      resolve_config)
from ridgeflow.sim.sweep import hardware_cost

TINY = dict(size=(64, 48), frames=8, supersample=1)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("flowbench")


def test_benchmark_json_keys_and_counts(cache):
    r = flow_benchmark("tuning", ["reference", "empty"], ("paper", "improved"), cache=cache,
                       seeds=[0], quiet=True, jobs=1, **TINY)
    assert r["seed_set"] == "tuning" and r["model"] == "fixed" and r["border"] == 8
    assert r["seeds"] == {"reference": [0], "empty": [0]}
    assert list(r["configs"]) == ["paper", "improved"]
    for name, c in r["configs"].items():
        assert c["fields"] == 2 * (8 - 7 + 1)        # 8 frames, 7 per flow field, 2 scenes
        assert c["memory_port"]["bytes_per_pixel"] == 17
        assert 0 < c["density"] <= 1
        for part in (c["overall"], c["per_family"]["reference"], c["per_family"]["empty"]):
            assert {"aae_deg", "epe_px", "pixels", *CLASSES} <= set(part)
            for k in CLASSES:
                assert set(part[k]) == {"v_rms", "v_p95", "epe_px", "pixels"}
        o = c["overall"]
        assert o["pixels"] == sum(c["per_family"][f]["pixels"] for f in ("reference", "empty"))
        assert o["floor"]["pixels"] > 0 and o["floor"]["v_rms"] > 0
        assert c["per_family"]["empty"]["obstacle"] == {"v_rms": None, "v_p95": None,
                                                       "epe_px": None, "pixels": 0}
    assert sorted(p.name for p in (cache / "scenes-64x48-8-1").iterdir()) == \
        ["empty-0000", "reference-0000"]
    # two workers give the same figures (the scenes now come from the cache)
    again = flow_benchmark("tuning", ["reference", "empty"], ("paper", "improved"),
                           cache=cache, seeds=[0], quiet=True, jobs=2, **TINY)
    assert again["configs"] == r["configs"]


def test_every_configuration_scored_on_the_same_frames(cache):
    ten = dict(TINY, frames=10)
    alone = flow_benchmark("tuning", ["reference"], ("paper",), cache=cache, seeds=[0],
                           quiet=True, jobs=1, **ten)
    assert alone["centres"] == [3, 6] and alone["configs"]["paper"]["fields"] == 4
    both = flow_benchmark("tuning", ["reference"], ("paper", "improved_t5"), cache=cache,
                          seeds=[0], quiet=True, jobs=1, **ten)
    assert both["centres"] == [4, 5]
    assert [c["fields"] for c in both["configs"].values()] == [2, 2]
    assert both["configs"]["improved_t5"]["memory_port"]["bytes_per_pixel"] == 25


def test_cli_json(cache, capsys):
    code = cli_module.main(["flow-bench", "--seed-set", "tuning", "--family", "reference",
                            "--seeds", "0", "--config", "paper", "--size", "64x48",
                            "--frames", "8", "--supersample", "1", "--cache", str(cache),
                            "--jobs", "1", "--quiet", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert "machine" in out and list(out["configs"]) == ["paper"]
    code = cli_module.main(["flow-bench", "--family", "reference", "--seeds", "0",
                            "--config", "paper", "--size", "64x48", "--frames", "8",
                            "--supersample", "1", "--cache", str(cache), "--jobs", "1",
                            "--quiet"])
    assert code == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[2].split()[:2] == ["paper", "overall"] and lines[2].split()[-1] == "17"


def _labels():
    lab = np.full((24, 24), LABEL_SKY, np.int16)
    lab[12:] = LABEL_FLOOR
    lab[10:14, 10:14] = LABEL_BOX0
    return lab


def test_exact_flow_in_gives_zero_error():
    rng = np.random.default_rng(0)
    gt = rng.uniform(-1, 1, (24, 24, 2)).astype(np.float32)
    pool = ErrorPool()
    pool.add(field_errors(gt, gt, np.ones((24, 24), bool), _labels()))
    r = pool.result()
    assert r["pixels"] == 8 * 8                      # the border of 8 excluded
    assert r["aae_deg"] == 0 and r["epe_px"] == 0
    for k in CLASSES:
        if r[k]["pixels"]:
            assert r[k]["v_rms"] == 0 and r[k]["v_p95"] == 0 and r[k]["epe_px"] == 0
    # interior rows 8..15: rows 12..15 floor (minus the box's 12..13 x 10..13)
    assert r["floor"]["pixels"] == 4 * 8 - 2 * 4 and r["obstacle"]["pixels"] == 4 * 4


def test_figures_against_a_hand_computation():
    gt = np.zeros((24, 24, 2), np.float32)
    est = gt.copy()
    lab = _labels()
    # floor pixels of the interior: 24; give 6 of them an error of 0.5 in v, the
    # others none; the obstacle pixels an error of (0.3, 0.4) (EPE 0.5)
    floor = np.argwhere((lab == LABEL_FLOOR)[8:16, 8:16]) + 8
    for y, x in floor[:6]:
        est[y, x, 1] = 0.5
    est[10:14, 10:14] = (0.3, 0.4)
    valid = np.ones((24, 24), bool)
    valid[0, 0] = False                              # outside the scored interior anyway
    pool = ErrorPool()
    pool.add(field_errors(est, gt, valid, lab))
    pool.add(field_errors(gt, gt, valid, lab))       # a second field without error
    r = pool.result()
    fl, ob = r["floor"], r["obstacle"]
    assert fl["pixels"] == 48 and ob["pixels"] == 32
    # rms: sqrt(6 * 0.25 / 48); p95 of 42 zeros and 6 halves: rank 0.95 * 47 = 44.65,
    # between sorted values 44 and 45 (both 0.5)
    assert fl["v_rms"] == pytest.approx(np.sqrt(6 * 0.25 / 48))
    assert fl["v_p95"] == pytest.approx(0.5) and fl["epe_px"] == pytest.approx(6 * 0.5 / 48)
    assert ob["v_rms"] == pytest.approx(np.sqrt(16 * 0.16 / 32))
    assert ob["v_p95"] == pytest.approx(0.4) and ob["epe_px"] == pytest.approx(0.25)
    assert r["epe_px"] == pytest.approx((6 * 0.5 + 16 * 0.5) / 128)
    # an error of (0.3, 0.4) on zero flow: arccos(1 / sqrt(1.25)) = 26.565 deg
    aae = np.degrees(np.arccos(1 / np.sqrt(1.25)))
    aae_v = np.degrees(np.arccos(1 / np.sqrt(1.25)))     # (0, 0.5) has the same length
    assert r["aae_deg"] == pytest.approx((16 * aae + 6 * aae_v) / 128)
    # floor_slow: every floor pixel (exact flow 0 <= 1 px/frame)
    assert r["floor_slow"] == fl
    # invalid pixels are not scored
    pool = ErrorPool()
    pool.add(field_errors(est, gt, np.zeros((24, 24), bool), lab))
    assert pool.result()["pixels"] == 0 and pool.result()["floor"]["v_rms"] is None


def test_memory_port_bytes_hand_counted():
    # paper and improved: 4 raw frames stored (4 bytes read, 1 written: the current
    # frame), 2 derivative sets of 3 bytes padded to 4 (8 read, 4 written): 17 bytes
    for name in ("paper", "improved"):
        m = memory_port_bytes(CONFIGS[name])
        assert m == {"stored_frames": 4, "stored_derivative_sets": 2, "frame_bytes": 1,
                     "derivative_set_bytes": 4, "read_bytes": 12, "written_bytes": 5,
                     "bytes_per_pixel": 17}, name
    # improved_t5: 4 stored sets: 4 + 16 read, 5 written
    t5 = memory_port_bytes(resolve_config("improved_t5"))
    assert (t5["read_bytes"], t5["written_bytes"], t5["bytes_per_pixel"]) == (20, 5, 25)
    # algorithm1: one derivative set (no set stored): 4 frames read, 1 written
    a1 = memory_port_bytes(CONFIGS["algorithm1"])
    assert (a1["stored_derivative_sets"], a1["bytes_per_pixel"]) == (0, 5)
    # 9-bit derivatives: 27 bits, 4 bytes
    assert derivative_set_bytes(resolve_config("improved_9bit")) == 4
    # and the sweep prints it
    assert hardware_cost(CONFIGS["paper"])["memory"]["port"]["bytes_per_pixel"] == 17


def test_errors(cache, capsys):
    with pytest.raises(InputError, match=r"unknown configuration 'nope' \(known: paper, "):
        resolve_config("nope")
    with pytest.raises(InputError, match="unknown seed set"):
        flow_benchmark("all", quiet=True)
    with pytest.raises(InputError, match="needs 9 frames per flow field, the scenes have 8"):
        flow_benchmark("tuning", ["reference"], ("improved_t5",), cache=cache, seeds=[0],
                       quiet=True, **TINY)
    with pytest.raises(InputError, match="--jobs must be at least 1"):
        flow_benchmark("tuning", ["reference"], ("paper",), cache=cache, seeds=[0],
                       quiet=True, jobs=0, **TINY)
    assert cli_module.main(["flow-bench", "--seeds", "5000"]) == 2
    assert "seed 5000 is not in the tuning set" in capsys.readouterr().err
