"""ridgeflow obstacle-bench: the JSON it prints, its cache, its parameters and errors (tiny scenes)."""

import json

import pytest

from ridgeflow.golden.obstacle.model import ObstacleParams
from ridgeflow.sim.cli import main as cli_module
from ridgeflow.sim.errors import InputError
from ridgeflow.sim.obstacle_bench import TARGETS, obstacle_benchmark, parse_ceiling, parse_params

TINY = dict(size=(64, 48), frames=8, supersample=1)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("bench")


def test_benchmark_json_and_cache(cache):
    params = ["spatial_size=3", "spatial_width=3", "spatial_min=5"]
    r = obstacle_benchmark("tuning", ["reference", "empty"], ("paper",), cache=cache,
                           params=params, seeds=[0], quiet=True, **TINY)
    assert r["seed_set"] == "tuning" and r["seeds"] == {"reference": [0], "empty": [0]}
    assert r["params"]["spatial_min"] == 5 and r["targets"] == TARGETS
    c = r["configs"]["paper"]
    for part in (c["overall"], c["per_family"]["reference"], c["per_scene"]["reference-0000"]):
        for k in ("precision", "object_recall", "floor_fp_rate", "recall", "iou",
                  "yaw_error_rad_per_frame", "instances", "frames_scored",
                  "steady_object_recall", "track_recall", "detection_delay_frames",
                  "object_frames", "object_frames_found", "tracks", "tracks_detected",
                  "tracks_never_detected"):
            assert k in part, k
        assert part["tracks_detected"] + part["tracks_never_detected"] == part["tracks"]
    assert c["overall"]["frames_scored"] == 4          # 8 frames, 7 per flow field, 2 scenes
    assert c["no_obstacle"]["frames_scored"] == 2      # the empty family's scene
    # the instances are the boxes camera.json lists, each once per scene
    listed = json.loads((cache / "scenes-64x48-8-1" / "reference-0000" / "camera.json")
                        .read_text())["obstacles"]
    assert c["per_scene"]["reference-0000"]["instances"] == len(listed) > 0
    assert c["overall"]["instances"] == len(listed) and c["no_obstacle"]["instances"] == 0
    assert c["no_obstacle"]["recall"] is None          # no obstacle pixel: no pixel recall
    # per_frame: each scene's k-th flow field together; the positions add up to overall
    assert [f["frame"] for f in c["per_frame"]] == [0, 1]
    assert all(f["frames_scored"] == 2 for f in c["per_frame"])
    for k in ("object_frames", "object_frames_found"):
        assert sum(f[k] for f in c["per_frame"]) == c["overall"][k], k
    assert all(f["instances"] == c["overall"]["instances"] for f in c["per_frame"])
    assert "track_recall" not in c["per_frame"][0]
    # steady: every flow field but the first; here the second alone
    second = c["per_frame"][1]
    assert c["overall"]["steady_object_recall"] == second["object_recall"]
    assert set(c["targets_met"]) == {"precision", "object_recall", "floor_fp_rate",
                                     "no_obstacle_floor_fp_rate", "all"}
    scenes = list((cache / "scenes-64x48-8-1").iterdir())
    assert sorted(p.name for p in scenes) == ["empty-0000", "reference-0000"]
    flows = sorted(p.name for p in (cache / "flow" / "paper").iterdir())
    assert flows == ["scenes-64x48-8-1-empty-0000.npz", "scenes-64x48-8-1-reference-0000.npz"]
    stamp = {p.name: p.stat().st_mtime_ns for p in (cache / "flow" / "paper").iterdir()}
    again = obstacle_benchmark("tuning", ["reference", "empty"], ("paper",), cache=cache,
                               params=params, seeds=[0], quiet=True, **TINY)
    assert again["configs"] == r["configs"]            # the same from the cache
    assert stamp == {p.name: p.stat().st_mtime_ns for p in (cache / "flow" / "paper").iterdir()}
    old = obstacle_benchmark("tuning", ["reference"], ("paper",), cache=cache, params=params,
                             seeds=[0], quiet=True, old_design=True, **TINY)
    assert old["params"]["sigma_px"] == 15 / 256 and old["params"]["sky_fit"] is False


def test_track_keys_agree_with_the_per_frame_scores(cache):
    """On the exact flow of a small scene a box is detectable in several flow fields: its
    track and the steady object recall follow from the fields' own scores."""
    r = obstacle_benchmark("tuning", ["reference"], flow="gt", cache=cache, seeds=[0],
                           params=["spatial_size=5", "spatial_width=9", "spatial_min=20"],
                           quiet=True, size=(128, 96), frames=8, supersample=1)
    c = r["configs"]["gt"]
    o, frames = c["overall"], c["per_frame"]
    assert len(frames) == 8 and o["frames_scored"] == 8          # the exact flow: every frame
    assert o["tracks"] == 1 and o["object_frames"] > 1
    later = frames[1:]
    found, counted = (sum(f[k] for f in later) for k in ("object_frames_found", "object_frames"))
    assert o["steady_object_recall"] == pytest.approx(found / counted)
    assert o["object_frames_found"] == sum(f["object_frames_found"] for f in frames)
    assert o["tracks_detected"] + o["tracks_never_detected"] == o["tracks"]
    assert o["instances_found"] == o["tracks_detected"] <= o["instances"]
    # one track: the fields in which it is detectable and found are the per-frame counts
    detectable = [k for k, f in enumerate(frames) if f["object_frames"]]
    hit = [k for k, f in enumerate(frames) if f["object_frames_found"]]
    assert all(f["object_frames"] <= 1 for f in frames)
    assert o["track_recall"] == (1.0 if set(hit) & set(detectable[:3]) else 0.0)
    assert o["detection_delay_frames"] == (hit[0] - detectable[0] if hit else None)


def test_candidate_ceiling(cache):
    # a 3x3 erosion (9 of 9): a smoothing that can only remove candidates
    params = ["spatial_size=3", "spatial_width=3", "spatial_min=9"]
    r = obstacle_benchmark("tuning", ["reference"], ("paper",), cache=cache, params=params,
                           seeds=[0, 1], quiet=True, ceiling=(0.5, 0.1), **TINY)
    c = r["configs"]["paper"]
    at_design, low = c["candidate_ceiling"]
    assert at_design["ratio"] == 0.5 and low["ratio"] == 0.1
    assert at_design["frames_scored"] == c["overall"]["frames_scored"]
    assert at_design["instances"] == c["overall"]["instances"]
    # Candidates before smoothing: a lower threshold keeps more of every instance and of
    # the floor; an erosion only removes candidates, so it finds no more pixels.
    assert low["recall"] >= at_design["recall"] >= c["overall"]["recall"]
    assert low["recall"] > at_design["recall"]
    assert low["floor_fp_rate"] >= at_design["floor_fp_rate"] >= c["overall"]["floor_fp_rate"]
    assert low["object_frames"] == at_design["object_frames"]
    assert low["object_frames_found"] >= at_design["object_frames_found"]
    without = obstacle_benchmark("tuning", ["reference"], ("paper",), cache=cache,
                                 params=params, seeds=[0, 1], quiet=True, **TINY)
    assert "candidate_ceiling" not in without["configs"]["paper"]
    assert without["configs"]["paper"]["overall"] == c["overall"]
    with pytest.raises(InputError, match="^--ceiling needs the noise-tied design"):
        obstacle_benchmark("tuning", ["reference"], ("paper",), cache=cache, seeds=[0],
                           quiet=True, old_design=True, ceiling=(0.5,), **TINY)


def test_oracle_ground(cache):
    params = ["spatial_size=3", "spatial_width=3", "spatial_min=5"]
    kw = dict(cache=cache, params=params, seeds=[0, 1], quiet=True, **TINY)
    detector = obstacle_benchmark("tuning", ["reference"], ("paper",), **kw)
    oracle = obstacle_benchmark("tuning", ["reference"], ("paper",), ground="oracle",
                                ceiling=(0.5,), **kw)
    assert detector["ground"] == "detector" and detector["obstacle_model"] == "fixed"
    assert oracle["ground"] == "oracle" and oracle["obstacle_model"] is None
    d, o = detector["configs"]["paper"]["overall"], oracle["configs"]["paper"]["overall"]
    assert o["frames_scored"] == d["frames_scored"] and o["instances"] == d["instances"]
    assert o != d
    ceiling = oracle["configs"]["paper"]["candidate_ceiling"][0]
    assert ceiling["ratio"] == 0.5 and ceiling["frames_scored"] == o["frames_scored"]
    # on the exact flow the true floor's fit leaves the obstacles and little else (on these
    # tiny scenes the design's detector, its rows taken by the boxes, finds none of them)
    exact = obstacle_benchmark("tuning", ["reference"], flow="gt", ground="oracle", **kw)
    e = exact["configs"]["gt"]["overall"]
    assert e["precision"] > 0.99 and e["recall"] > 0.2 and e["floor_fp_rate"] < 0.001
    assert e["yaw_error_rad_per_frame"] < 1e-5
    design = obstacle_benchmark("tuning", ["reference"], flow="gt", **kw)
    assert design["configs"]["gt"]["overall"]["recall"] < e["recall"]
    with pytest.raises(InputError, match="^unknown ground model 'x' \\(known: detector, oracle\\)$"):
        obstacle_benchmark("tuning", ["reference"], ground="x", **kw)


def test_prefilter(cache):
    params = ["spatial_size=3", "spatial_width=3", "spatial_min=5"]
    kw = dict(cache=cache, seeds=[0, 1], quiet=True, **TINY)
    design = obstacle_benchmark("tuning", ["reference"], ("paper",), params=params, **kw)
    none = obstacle_benchmark("tuning", ["reference"], ("paper",),
                              params=params + ["prefilter_taps=1"], **kw)
    assert list(design["params"]["prefilter_taps"]) == [1, 1, 1, 2, 1, 1, 1]
    assert list(none["params"]["prefilter_taps"]) == [1]
    p, q = design["configs"]["paper"]["overall"], none["configs"]["paper"]["overall"]
    assert q["frames_scored"] == p["frames_scored"] and q["instances"] == p["instances"]
    assert q != p
    with pytest.raises(InputError, match="^--param prefilter_taps: pre-filter taps must sum to "
                                         "a power of two, not 3$"):
        parse_params(["prefilter_taps=1,1,1"])
    with pytest.raises(InputError, match="^--param prefilter_taps: a pre-filter mask has an odd "
                                         "number of taps, 1 to 15, not 2$"):
        parse_params(["prefilter_taps=1,2"])


def test_parse_ceiling():
    assert parse_ceiling("0.5,0.25,0.5") == (0.5, 0.25)
    for bad in ("", "0", "a", "0.5,,0.2", "5"):
        with pytest.raises(InputError, match="^--ceiling expects ratios in \\(0, 4\\] separated"):
            parse_ceiling(bad)


def test_cli_prints_one_json_object(cache, capsys):
    assert cli_module.main(["obstacle-bench", "--seed-set", "tuning", "--family", "empty",
                            "--seeds", "0", "--config", "paper", "--cache", str(cache),
                            "--size", "64x48", "--frames", "8", "--supersample", "1",
                            "--param", "spatial_size=3", "--param", "spatial_width=3",
                            "--param", "spatial_min=5",
                            "--brief", "--quiet"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert "machine" in r and "per_scene" not in r["configs"]["paper"]
    assert r["configs"]["paper"]["overall"]["instances"] == 0


def test_parse_params():
    p = parse_params(["noise_scale=2.5", "sky_fit=false", "spatial_min=17"])
    assert p == ObstacleParams(noise_scale=2.5, sky_fit=False, spatial_min=17)
    assert parse_params([], old_design=True) == ObstacleParams.old_design()
    with pytest.raises(InputError, match="^--param expects NAME=VALUE with NAME one of "):
        parse_params(["nope=1"])
    with pytest.raises(InputError, match="^--param spatial_min: 'x' is not a int$"):
        parse_params(["spatial_min=x"])
    with pytest.raises(InputError, match="^--param: noise_decay must be 0, 1/2, 3/4 or 7/8"):
        parse_params(["noise_decay=0.6"])


@pytest.mark.parametrize("argv, message", [
    (["--seeds", "5000"], "seed 5000 is not in the held-out set (1000..1023)"),
    (["--seeds", "a"], "--seeds expects integers separated by commas, not 'a'"),
    (["--size", "64"], "--size expects WxH (each at least 16), not '64'"),
    (["--config", "nope"], "unknown configuration 'nope'"),
    (["--ceiling", "0.5,x"], "--ceiling expects ratios in (0, 4] separated by commas, not '0.5,x'"),
    (["--param", "prefilter_taps=1,2"],
     "--param prefilter_taps: a pre-filter mask has an odd number of taps, 1 to 15, not 2"),
    (["--ground", "oracle", "--obstacle-model", "float"],
     "--ground oracle runs its own float decision: it takes no --obstacle-model"),
])
def test_cli_errors(capsys, tmp_path, argv, message):
    assert cli_module.main(["obstacle-bench", "--cache", str(tmp_path), "--quiet", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ridgeflow: error: ") and message in err and "\n" not in err
