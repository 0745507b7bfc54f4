"""Obstacle metrics on hand-made masks and labels whose answers are known."""

import json

import numpy as np
import pytest

from ridgeflow.golden.obstacle.metrics import (KEYS, ObstacleScore, floor_fp_rate, iou, median,
                                               object_recall, precision, recall,
                                               yaw_error_rad_per_frame)

H, W = 12, 64


def boxes(*labels):
    """Instance labels: box ``i`` (10 x 10 = 100 px) at columns ``12 i .. 12 i + 10``."""
    inst = np.zeros((H, W), np.int32)
    for lab in labels:
        inst[1:11, 12 * (lab - 1):12 * (lab - 1) + 10] = lab
    return inst


def add_frame(score, inst, detected, detectable=None, sequence="s", frame=None, obstacles=None):
    """One frame: ``detected`` labels fully marked, ``detectable`` labels (default: all)
    detectable."""
    gt = inst > 0
    pred = np.isin(inst, list(detected)) & gt
    det = gt if detectable is None else np.isin(inst, list(detectable)) & gt
    score.add(pred, gt, np.ones((H, W), bool), ~gt, inst, det, sequence=sequence, frame=frame,
              obstacles=obstacles)


def test_three_tracks_detected_at_once_at_the_third_frame_and_never():
    sc = ObstacleScore()
    inst = boxes(1, 2, 3)
    for t in range(6):
        # track 1 from its first frame, track 2 from its third (t = 2), track 3 never
        add_frame(sc, inst, {1} | ({2} if t >= 2 else set()), obstacles=3)
    r = sc.result()
    assert r["instances"] == 3 and r["instances_found"] == 2
    assert r["tracks"] == 3 and r["tracks_detected"] == 2 and r["tracks_never_detected"] == 1
    assert r["track_recall"] == pytest.approx(2 / 3)
    assert r["detection_delay_frames"] == 1.0              # median of 0 and 2; track 3 left out
    assert r["object_frames"] == 18 and r["object_frames_found"] == 6 + 4
    assert r["object_recall"] == pytest.approx(10 / 18)
    assert r["steady_object_recall"] == pytest.approx((5 + 4) / 15)   # frames 1..5
    assert r["recall"] == pytest.approx(10 / 18) and r["precision"] == 1.0
    assert r["frames_scored"] == 6


def test_a_track_counts_from_its_first_detectable_frame():
    sc = ObstacleScore()
    inst = boxes(1, 2)
    for t in range(7):
        # track 1: detectable from t = 2 on, found at t = 5: its 4th detectable frame,
        # outside the first three, 3 frames late; track 2: detectable from t = 3, found at once
        detectable = ({1} if t >= 2 else set()) | ({2} if t >= 3 else set())
        detected = ({1} if t >= 5 else set()) | ({2} if t >= 3 else set())
        add_frame(sc, inst, detected, detectable, frame=t, obstacles=2)
    r = sc.result()
    assert r["tracks"] == 2 and r["tracks_detected"] == 2 and r["tracks_never_detected"] == 0
    assert r["track_recall"] == 0.5
    assert r["detection_delay_frames"] == 1.5              # median of 3 and 0
    assert r["object_frames"] == 5 + 4


def test_sequences_keep_their_tracks_apart_and_merge():
    inst = boxes(1)
    a, b = ObstacleScore(), ObstacleScore()
    for t in range(4):
        add_frame(a, inst, {1} if t == 0 else set(), sequence="a", obstacles=1)
        add_frame(b, inst, {1} if t == 3 else set(), sequence="b", obstacles=1)
    both = ObstacleScore()
    both.merge(a)
    both.merge(b)
    r = both.result()
    assert r["instances"] == 2 and r["tracks"] == 2 and r["tracks_detected"] == 2
    assert r["track_recall"] == 0.5                        # b's box: found in its 4th frame
    assert r["detection_delay_frames"] == 1.5              # median of 0 and 3
    assert r["steady_object_recall"] == pytest.approx(1 / 6)
    # frames scored apart (the benchmark's per-frame scores) merge into the same tracks
    parts = ObstacleScore()
    for t in range(4):
        for name, hit in (("a", t == 0), ("b", t == 3)):
            one = ObstacleScore()
            add_frame(one, inst, {1} if hit else set(), sequence=name, frame=t, obstacles=1)
            parts.merge(one)
    assert parts.result() == r


def test_a_listed_obstacle_never_detectable_counts_as_an_instance():
    sc = ObstacleScore()
    inst = boxes(1)
    for _ in range(3):
        add_frame(sc, inst, set(), detectable=set(), obstacles=2)   # a box out of view too
    r = sc.result()
    assert r["instances"] == 2 and r["instances_found"] == 0
    assert r["object_frames"] == 0 and r["tracks"] == 0
    for k in ("object_recall", "steady_object_recall", "track_recall",
              "detection_delay_frames", "precision"):
        assert r[k] is None, k
    assert r["recall"] == 0.0 and r["floor_fp_rate"] == 0.0


def test_ratios_without_a_denominator_have_no_value_and_totals_skip_them():
    empty = np.zeros((H, W), bool)
    valid = np.ones((H, W), bool)
    quiet = ObstacleScore()                  # a scene without obstacles, nothing detected
    quiet.add(empty, empty, valid, ~empty)
    r = quiet.result()
    for k in ("precision", "recall", "iou", "object_recall", "steady_object_recall",
              "track_recall", "detection_delay_frames", "yaw_error_rad_per_frame"):
        assert r[k] is None, k
    assert r["floor_fp_rate"] == 0.0 and r["instances"] == 0
    text = json.loads(json.dumps(r))
    assert text["precision"] is None and "null" in json.dumps(r)
    # one false positive on the floor of a scene without obstacles: a precision of 0 is a value
    fp = empty.copy()
    fp[0, 0] = True
    noisy = ObstacleScore()
    noisy.add(fp, empty, valid, ~empty)
    assert noisy.result()["precision"] == 0.0
    # a scene with a box half found: the total is that scene's, the quiet one adds nothing
    gt = boxes(1) > 0
    half = gt & (np.arange(W) < 5)[None, :]
    found = ObstacleScore()
    found.add(half, gt, valid, ~gt)
    total = ObstacleScore()
    total.merge(quiet)
    total.merge(found)
    t, f = total.result(), found.result()
    for k in KEYS:
        assert t[k] == f[k], k
    assert t["precision"] == 1.0 and t["recall"] == 0.5 and t["object_recall"] == 1.0


def test_frame_functions_without_a_denominator():
    empty = np.zeros((4, 5), bool)
    assert precision(empty, empty) is None and recall(empty, empty) is None
    assert iou(empty, empty) is None and floor_fp_rate(empty, empty) is None
    assert object_recall(empty, np.zeros((4, 5), np.int32)) is None
    assert yaw_error_rad_per_frame([], []) is None
    assert median([]) is None and median([3]) == 3.0 and median([4, 0, 2, 1]) == 1.5


def test_masks_alone_count_each_frames_components():
    """Without labels that hold over a sequence (a ground-truth mask only) there are no
    tracks: each frame's connected components are its instances."""
    sc = ObstacleScore()
    gt = boxes(1, 2) > 0
    valid = np.ones((H, W), bool)
    sc.add(gt & (boxes(1) > 0), gt, valid, ~gt)
    sc.add(gt, gt, valid, ~gt)
    r = sc.result()
    assert r["instances"] == 4 and r["instances_found"] == 3
    assert r["object_frames"] == 4 and r["object_recall"] == 0.75
    assert r["steady_object_recall"] == 1.0
    assert r["tracks"] == 0 and r["track_recall"] is None
