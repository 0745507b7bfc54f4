"""Bad inputs over every command: one line ``ridgeflow: error: ...``, exit status 2, no
traceback, and no input file changed (the sha256 of every file in the input tree, and of
the bundled data, before and after).

Then, per command that writes files, an output folder equal to, inside or containing an
input is refused (nothing written, the inputs unchanged), and a normal run beside the
inputs still works and leaves no temporary file.  synth, pnr and package read one input,
``--camera``: their refusals are checked here, their normal runs (minutes of Yosys,
nextpnr, Icarus) in tests/sim/toolchain.  scene, export and build read no input file.

The commands run in-process (:func:`ridgeflow.sim.cli.main.main`); only the video cases,
where the decoder prints from C on file descriptor 2, run as a subprocess."""

from __future__ import annotations

import hashlib
import json
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from ridgeflow.golden.io.bundled import DATA_DIR
from ridgeflow.golden.io.images import list_frames, load_grey
from ridgeflow.sim.cli.main import main
from ridgeflow.sim.sequences import BUNDLED

W, H = 32, 32                      # the plain frames: large enough for the flow core
SCENE_W, SCENE_H = 64, 48          # the scene: large enough for the detector's windows


def _frames(directory, n=8, size=(W, H), ext="png", seed=0):
    directory.mkdir(parents=True)
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.integers(0, 256, (size[1] + 8, size[0] + 8), np.uint8),
                            (5, 5), 1.5)
    for t in range(n):
        cv2.imwrite(str(directory / f"f{t:02d}.{ext}"), base[4:4 + size[1], t % 3:t % 3 + size[0]])
    return directory


def _camera(path, **changes):
    cam = {"focal_px": 50.0, "cx": 31.5, "cy": 23.5, "height_m": 0.45, "pitch_deg": 12.0}
    cam.update(changes)
    path.write_text(json.dumps(cam))


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """The input tree: frame folders good and bad, a scene, camera files, junk files."""
    root = tmp_path_factory.mktemp("inputs")
    _frames(root / "png")
    _frames(root / "pgm", ext="pgm")
    _frames(root / "few", n=2)
    _frames(root / "tiny", size=(8, 8))
    _frames(root / "mixed")
    cv2.imwrite(str(root / "mixed" / "f03.png"), np.zeros((H, W - 2), np.uint8))
    (root / "text").mkdir()
    for t in range(8):
        (root / "text" / f"f{t:02d}.png").write_text("not a picture\n")
    (root / "empty").mkdir()
    (root / "text.mp4").write_text("a text file, not a video\n")
    (root / "bad.flo").write_bytes(b"PIEH" + b"\x00" * 5)
    (root / "bad.json").write_text("{ not json")
    (root / "waveform.vcd").write_text("$enddefinitions $end\n")
    (root / "waveform.vcd.json").write_text("[1, 2]")
    assert main(["scene", "--out", str(root / "scene"), "--name", "near_obstacle",
                 "--width", str(SCENE_W), "--height", str(SCENE_H), "--frames", "8",
                 "--supersample", "1", "--quiet"]) == 0
    cams = root / "cameras"
    cams.mkdir()
    _camera(cams / "far.json", cx=1e9, cy=-5e9)
    _camera(cams / "small.json", cx=15.5, cy=15.5)
    _camera(cams / "cy_far.json", cy=3.0 * SCENE_H)
    _camera(cams / "focal_negative.json", focal_px=-5.0)
    _camera(cams / "height_zero.json", height_m=0.0)
    _camera(cams / "pitch.json", pitch_deg=95.0)
    _camera(cams / "text_field.json", focal_px="fifty")
    _camera(cams / "bool_field.json", cx=True)
    _camera(cams / "size.json", width=320, height=240)
    (cams / "missing.json").write_text(json.dumps({"focal_px": 50.0}))
    (cams / "list.json").write_text("[50, 31.5, 23.5]")
    (cams / "nan.json").write_text('{"focal_px": NaN, "cx": 31.5, "cy": 23.5, '
                                   '"height_m": 0.45, "pitch_deg": 12}')
    (cams / "not_json.json").write_text("focal_px = 50")
    return root


def tree_digest(*roots) -> dict[str, str]:
    """sha256 of every file under ``roots``, by path."""
    out = {}
    for root in roots:
        for p in sorted(Path(root).rglob("*")):
            if p.is_file() and "__pycache__" not in p.parts:
                out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def run_in_process(argv, capsys):
    """(exit status, stderr lines) of ``ridgeflow argv`` run in this process."""
    try:
        rc = main(argv)
    except SystemExit as exc:           # argparse's own errors
        rc = exc.code
    err = capsys.readouterr().err
    return rc, err


def run_subprocess(argv):
    """(exit status, stderr) of ``ridgeflow argv`` in a new Python process: what the
    video decoder prints from C reaches this stderr."""
    r = subprocess.run([sys.executable, "-m", "ridgeflow.sim.cli", *argv],
                       capture_output=True, text=True, timeout=300)
    return r.returncode, r.stderr


def assert_one_error_line(rc, err, message):
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert rc == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith("ridgeflow: error: "), err
    assert re.search(message, lines[0]), lines[0]


#: (id, argv, message): ``{in}`` is the input tree, ``{out}`` a fresh folder outside it,
#: ``{data}`` the bundled data; ``message`` a regular expression the line must match.
CASES = [
    # frames: missing, unreadable, the wrong sizes, too few
    ("flow-missing-dir", "flow {in}/nothing --out {out}", "no such frame directory or video"),
    ("flow-empty-dir", "flow {in}/empty --out {out}", "no image frames in"),
    ("flow-text-frames", "flow {in}/text --out {out}", "cannot read image"),
    ("flow-mixed-sizes", "flow {in}/mixed --out {out}", "f03.png is 30x32, expected 32x32"),
    ("flow-tiny-frames", "flow {in}/tiny --out {out}", "8x8, smaller than the 17x17"),
    ("flow-too-few", "flow {in}/few --out {out}", "needs at least 7"),
    ("flow-not-a-frame-file", "flow {in}/bad.json --out {out}", "cannot open video"),
    ("flow-unknown-config", "flow {in}/png --out {out} --config nope",
     "unknown configuration|nope"),
    ("flow-unknown-model", "flow {in}/png --out {out} --model nope", "invalid choice"),
    # numbers
    ("flow-max-flow-negative", "flow {in}/png --out {out} --max-flow -1",
     "--max-flow must be a positive number"),
    ("flow-max-flow-zero", "flow {in}/png --out {out} --max-flow 0", "--max-flow must be"),
    ("flow-max-flow-nan", "flow {in}/png --out {out} --max-flow nan", "--max-flow must be"),
    ("flow-max-flow-inf", "flow {in}/png --out {out} --max-flow inf", "--max-flow must be"),
    ("flow-max-flow-text", "flow {in}/png --out {out} --max-flow lots", "invalid float value"),
    # outputs over or into the inputs
    ("flow-out-is-input", "flow {in}/png --out {in}/png", "is the input folder"),
    ("flow-out-is-pgm-input", "flow {in}/pgm --out {in}/pgm", "is the input folder"),
    ("flow-out-inside-input", "flow {in}/png --out {in}/png/flow", "is inside the input"),
    ("flow-out-holds-input", "flow {in}/png --out {in}", "contains the input folder"),
    ("flow-out-is-video", "flow {in}/text.mp4 --out {in}/text.mp4", "is the input file"),
    ("flow-out-holds-video", "flow {in}/text.mp4 --out {in}", "contains the input file"),
    ("flow-out-in-bundled", "flow translating_tree --out {data}/translating_tree/o",
     "inside the input folder"),
    ("sim-out-is-input", "sim {in}/png --stage der --out {in}/png --quiet",
     "is the input folder"),
    ("sim-vcd-replaces-frame", "sim {in}/png --stage der --vcd {in}/png/f00.png --quiet",
     "waveform .* is inside the input folder"),
    ("demo-out-is-bundled", "demo --out {data}/yosemite --config paper",
     "is the input folder"),
    ("demo-out-holds-bundled", "demo --out {data} --config paper", "contains the input"),
    # sim
    ("sim-stall", "sim {in}/png --stage der --stall 1.5", "--stall must be in"),
    ("sim-vblank", "sim {in}/png --stage der --vblank -1", "--vblank must be >= 0"),
    ("sim-seed", "sim {in}/png --stage der --seed -1", "--seed must be an integer >= 0"),
    ("sim-frames-slice", "sim {in}/png --stage der --frames x", "--frames must be A:B"),
    ("sim-frames-negative-looking", "sim {in}/png --stage der --frames -3:",
     "needs at least 5 frames for one output, got 3"),
    ("flow-out-missing", "flow {in}/png --out --quiet", "--out: expected one argument"),
    ("sim-crop-zero", "sim {in}/png --stage der --crop 0x0", "--crop size must be positive"),
    ("sim-crop-negative", "sim {in}/png --stage der --crop -4x4",
     "--crop must be WxH or WxH\\+X\\+Y, not '-4x4'"),
    ("sim-crop-too-large", "sim {in}/png --stage der --crop 99x99", "larger than the 32x32"),
    ("sim-flow-too-narrow", "sim {in}/png --stage flow --crop 20x20",
     "narrower than the flow pipeline"),
    ("sim-data-width", "sim {in}/png --stage sensor --backend verilator --data-width 100",
     "--data-width must be 64, 128, 256 or 512"),
    ("sim-mem-outstanding", "sim {in}/png --stage sensor --backend verilator "
     "--mem-outstanding 0", "--mem-outstanding must be a positive"),
    ("sim-unknown-config", "sim {in}/png --stage der --config nope", "nope"),
    # eval and compare
    ("eval-bad-flo", "eval {in}/png --gt {in}/bad.flo --at f03.png", "bad.flo"),
    ("eval-border", "eval {in}/png --gt {in}/bad.flo --at f03.png --border -1",
     "--border must be >= 0"),
    ("eval-unknown-frame", "eval {in}/png --gt {in}/scene/flow/frame0003.flo --at nope.png",
     "nope.png"),
    ("compare-no-sidecar", "compare {in}/bad.json {in}/png", "no sidecar"),
    ("compare-bad-sidecar", "compare {in}/waveform.vcd {in}/png", "sidecar"),
    ("compare-max-listed", "compare {in}/waveform.vcd {in}/png --max-listed -1",
     "--max-listed must be an integer >= 0"),
    # obstacles: sizes, cameras, ground truth
    ("obstacles-resize-small", "obstacles {in}/scene --out {out} --resize 8x8",
     "--resize 8x8 is smaller than the 33x17"),
    ("obstacles-resize-negative", "obstacles {in}/scene --out {out} --resize -10x20",
     "--resize expects WxH .*'-10x20'"),
    ("obstacles-resize-negative-eq", "obstacles {in}/scene --out {out} --resize=-10x20",
     "--resize expects WxH .*'-10x20'"),
    ("obstacles-resize-huge", "obstacles {in}/scene --out {out} --resize 100000x100000",
     "larger than 16384"),
    ("obstacles-resize-one-number", "obstacles {in}/scene --out {out} --resize 64",
     "--resize expects WxH"),
    ("obstacles-resize-improved", "obstacles {in}/scene --out {out} --resize 40x20 "
     "--config improved", "smaller than the 33x31"),
    ("obstacles-frames-too-small", "obstacles {in}/png --camera {in}/cameras/small.json "
     "--out {out}", "the frames of png \\(32x32\\) are smaller than the 33x17"),
    ("obstacles-max-frames", "obstacles {in}/scene --out {out} --max-frames 0",
     "--max-frames must be at least 1"),
    ("obstacles-nothing-to-do", "obstacles {in}/scene", "nothing to do"),
    ("obstacles-camera-far", "obstacles {in}/scene --camera {in}/cameras/far.json --out {out}",
     "field cx 1e\\+09 is far outside the 64x48 frames"),
    ("obstacles-camera-cy-far", "obstacles {in}/scene --camera {in}/cameras/cy_far.json "
     "--out {out}", "field cy 144 is far outside"),
    ("obstacles-camera-focal", "obstacles {in}/scene --camera {in}/cameras/focal_negative.json "
     "--out {out}", "focal_px must be positive"),
    ("obstacles-camera-height", "obstacles {in}/scene --camera {in}/cameras/height_zero.json "
     "--out {out}", "height_m"),
    ("obstacles-camera-pitch", "obstacles {in}/scene --camera {in}/cameras/pitch.json "
     "--out {out}", "pitch_deg must be in"),
    ("obstacles-camera-text", "obstacles {in}/scene --camera {in}/cameras/text_field.json "
     "--out {out}", "field focal_px must be a finite number"),
    ("obstacles-camera-bool", "obstacles {in}/scene --camera {in}/cameras/bool_field.json "
     "--out {out}", "field cx must be a finite number"),
    ("obstacles-camera-nan", "obstacles {in}/scene --camera {in}/cameras/nan.json --out {out}",
     "field focal_px must be a finite number"),
    ("obstacles-camera-size", "obstacles {in}/scene --camera {in}/cameras/size.json --out {out}",
     "are for 320x240 images"),
    ("obstacles-camera-missing", "obstacles {in}/scene --camera {in}/cameras/missing.json "
     "--out {out}", "missing fields cx, cy"),
    ("obstacles-camera-list", "obstacles {in}/scene --camera {in}/cameras/list.json --out {out}",
     "expected a JSON object"),
    ("obstacles-camera-not-json", "obstacles {in}/scene --camera {in}/cameras/not_json.json "
     "--out {out}", "not valid JSON"),
    ("obstacles-camera-absent", "obstacles {in}/png --out {out}", "does not exist"),
    ("obstacles-gt-masks-missing", "obstacles {in}/scene --json --gt-masks {in}/nothing "
     "--quiet", "no ground-truth masks"),
    ("obstacles-flow-gt-footage", "obstacles {in}/png --camera {in}/scene/camera.json "
     "--json --flow gt --quiet", "are for 64x48 images|--flow gt"),
    ("obstacles-out-is-scene", "obstacles {in}/scene --out {in}/scene", "is the input folder"),
    ("obstacles-out-in-scene", "obstacles {in}/scene --out {in}/scene/result",
     "is inside the input folder"),
    ("obstacles-out-holds-camera", "obstacles {in}/scene --camera {in}/cameras/size.json "
     "--out {in}/cameras", "is the input folder|contains the input file"),
    ("obstacles-out-holds-gt", "obstacles {in}/scene --json --gt-masks {in}/scene/masks "
     "--out {in}/scene/masks", "is inside the input folder"),
    # hardware commands: numbers, cameras, configurations (all before any tool runs)
    ("export-width", "export --out {out} --width 0", "frame width must be a positive"),
    ("export-width-huge", "export --out {out} --stage der --width 70000 --height 16",
     "--width 70000 is larger than the hardware's largest frame side, 4096"),
    ("synth-height-huge", "synth --out {out} --stage der --height 5000",
     "--height 5000 is larger than"),
    ("package-width-huge", "package --out {out} --width 8192", "--width 8192 is larger than"),
    ("sim-max-width-huge", "sim {in}/png --stage der --max-width 5000",
     "--max-width\\) 5000 is larger than"),
    ("flow-hdl-too-narrow", "flow {in}/tiny --out {out} --model hdl", "smaller than the 27x17"),
    ("export-data-width", "export --out {out} --data-width 100",
     "--data-width must be 64, 128, 256 or 512"),
    ("export-unknown-config", "export --out {out} --config nope", "unknown configuration"),
    ("build-clock", "build --device xc4vfx60 --out {out} --clock-mhz -5",
     "--clock-mhz must be positive"),
    ("build-data-width", "build --device xc4vfx60 --out {out} --data-width 3",
     "--data-width must be"),
    ("build-seed", "build --board ulx3s-85f --out {out} --seed -1", "--seed must be"),
    ("build-height", "build --device xc4vfx60 --out {out} --height -3",
     "--height must be positive"),
    ("synth-timeout", "synth --stage der --out {out} --timeout -1", "--timeout must be"),
    ("synth-depth", "synth --stage der --out {out} --depth -2", "--depth must be"),
    ("synth-data-width", "synth --out {out} --data-width 7", "--data-width must be"),
    ("synth-camera-far", "synth --stage obstacles --width 64 --height 48 --out {out} "
     "--camera {in}/cameras/far.json", "far outside the 64x48"),
    ("synth-out-holds-camera", "synth --stage obstacles --width 64 --height 48 "
     "--camera {in}/scene/camera.json --out {in}/scene", "contains the input file"),
    ("pnr-seed", "pnr --stage der --out {out} --seed -1", "--seed must be"),
    ("pnr-timeout", "pnr --stage der --out {out} --timeout 0", "--timeout must be positive"),
    ("pnr-target", "pnr --stage der --out {out} --target-mhz -1", "--target-mhz must be"),
    ("pnr-target-nan", "pnr --stage der --out {out} --target-mhz nan", "--target-mhz must be"),
    ("pnr-timeout-nan", "pnr --stage der --out {out} --timeout nan", "--timeout must be"),
    ("build-clock-inf", "build --device xc4vfx60 --out {out} --clock-mhz inf",
     "--clock-mhz must be positive"),
    ("pnr-data-width", "pnr --out {out} --data-width 5", "--data-width must be"),
    ("pnr-camera-text", "pnr --stage obstacles --width 64 --height 48 --out {out} "
     "--camera {in}/cameras/text_field.json", "focal_px must be a finite number"),
    ("pnr-table-junk", "pnr --table {in}/bad.json", "not a report.json|cannot read"),
    ("package-name", "package --out {out} --name a-b --no-obstacles --tb-frames 0",
     "Module name must be a Verilog identifier"),
    ("sim-max-width-zero", "sim {in}/png --stage der --max-width 0",
     "--max-width must be an integer >= 1"),
    ("package-width", "package --out {out} --width 0", "frame width must be an integer"),
    ("package-tb-frames", "package --out {out} --tb-frames -1", "--tb-frames must be 0"),
    ("package-data-width", "package --out {out} --data-width 9", "--data-width must be"),
    ("package-camera-far", "package --out {out} --width 64 --height 48 "
     "--camera {in}/cameras/far.json", "far outside the 64x48"),
    ("package-camera-size", "package --out {out} --width 64 --height 48 "
     "--camera {in}/cameras/size.json", "are for 320x240 images"),
    ("package-out-holds-camera", "package --out {in} --width 64 --height 48 "
     "--camera {in}/scene/camera.json", "contains the input file"),
    ("package-out-is-camera", "package --out {in}/scene/camera.json --width 64 --height 48 "
     "--camera {in}/scene/camera.json", "is the input file"),
    # scene and the benchmarks
    ("scene-width", "scene --out {out} --name straight --width 0", "width must be"),
    ("scene-frames", "scene --out {out} --name straight --frames 0", "frames must be"),
    ("scene-supersample", "scene --out {out} --name straight --supersample 0",
     "supersample must be"),
    ("scene-box", "scene --out {out} --box 1,2,3", "--box expects X,Z,W,D,H"),
    ("scene-box-negative", "scene --out {out} --box -0.5,2,0.3", "--box expects X,Z,W,D,H"),
    ("scene-unknown-name", "scene --out {out} --name nope", "unknown scene"),
    ("scene-unknown-family", "scene --out {out} --family nope", "unknown scene family"),
    ("obstacle-bench-size", "obstacle-bench --cache {out} --size 8x8", "--size expects WxH"),
    ("obstacle-bench-frames", "obstacle-bench --cache {out} --frames 0", "--frames must be"),
    ("obstacle-bench-supersample", "obstacle-bench --cache {out} --supersample 0",
     "--supersample must be"),
    ("obstacle-bench-seeds", "obstacle-bench --cache {out} --seeds x", "--seeds expects"),
    ("bench-sizes", "bench golden --sizes 3x", "--sizes expects WxH"),
    ("bench-frames", "bench golden --frames 0", "--frames must be an integer >= 1"),
    ("bench-crop", "bench sim --crop 64", "--crop must be WxH"),
    ("bench-unknown-config", "bench golden --config nope", "nope"),
    ("bench-opencv-repeat", "bench-opencv --repeat 0", "--repeat must be >= 1"),
    ("sweep-size", "sweep --size 0x0", "--size must be positive"),
    ("sweep-unknown", "sweep --only nope", "unknown candidate"),
    ("report-unknown", "report --run nope", "unknown measurement"),
]


def _argv(template, inputs, out):
    return [a.format(**{"in": inputs, "out": out, "data": DATA_DIR}) for a in template.split()]


def test_the_table_is_large():
    assert len(CASES) >= 64
    assert len({c[0] for c in CASES}) == len(CASES)


@pytest.mark.parametrize("argv, message", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input(argv, message, inputs, tmp_path, capsys):
    out = tmp_path / "out"
    before = tree_digest(inputs, DATA_DIR)
    rc, err = run_in_process(_argv(argv, inputs, out), capsys)
    assert_one_error_line(rc, err, message)
    assert tree_digest(inputs, DATA_DIR) == before


@pytest.mark.parametrize("argv, message", [
    ("flow {in}/text.mp4 --out {out} --quiet", "cannot open video: .*text.mp4"),
    ("obstacles {in}/text.mp4 --camera {in}/scene/camera.json --out {out} --quiet",
     "cannot open video: .*text.mp4"),
    # no Amaranth "created but never used" warnings after the line, printed at exit
    ("export --out {out} --stage der --width 70000 --height 16", "--width 70000 is larger"),
    ("export --out {out} --stage sensor --width 16 --height 16", "max_width must be at least"),
], ids=["flow-text-mp4", "obstacles-text-mp4", "export-too-wide", "export-too-narrow"])
def test_only_our_line_reaches_stderr(argv, message, inputs, tmp_path):
    """In a process of its own: what FFmpeg and OpenCV print from C, and warnings printed
    at exit, would reach this stderr."""
    before = tree_digest(inputs)
    rc, err = run_subprocess(_argv(argv, inputs, tmp_path / "out"))
    assert_one_error_line(rc, err, message)
    assert "moov atom" not in err.split("(")[0]
    assert tree_digest(inputs) == before


def _no_temporary_files(folder):
    left = [p for p in folder.rglob(".*") if ".part" in p.name]
    assert not left, left


#: The three refused places of an output folder, for an input folder ``d``.
PLACES = {"equal": lambda d: d, "inside": lambda d: d / "out", "containing": lambda d: d.parent}


def refused(argv, capsys, *roots, message):
    before = tree_digest(*roots)
    rc, err = run_in_process([str(a) for a in argv], capsys)
    assert_one_error_line(rc, err, message)
    assert tree_digest(*roots) == before


MESSAGES = {"equal": "is the input", "inside": "is inside the input",
            "containing": "contains the input"}


@pytest.mark.parametrize("ext", ["png", "pgm"])
@pytest.mark.parametrize("place", PLACES)
def test_flow_refuses_an_output_over_its_frames(ext, place, tmp_path, capsys):
    frames = _frames(tmp_path / "seq" / "frames", ext=ext)
    refused(["flow", frames, "--out", PLACES[place](frames), "--quiet"], capsys,
            tmp_path, message=MESSAGES[place])
    assert not (frames / "out").exists()


@pytest.mark.parametrize("ext", ["png", "pgm"])
def test_flow_beside_its_frames_and_twice(ext, tmp_path, capsys):
    frames = _frames(tmp_path / "frames", ext=ext)
    before = tree_digest(frames)
    out = tmp_path / "flow"
    for _ in range(2):                  # a second run sees the same frames, nothing more
        assert main(["flow", str(frames), "--out", str(out), "--quiet"]) == 0
        assert tree_digest(frames) == before
        assert sorted(p.name for p in out.iterdir()) == ["f03.flo", "f03.png", "f04.flo",
                                                         "f04.png"]
    assert "wrote 2 flow fields" in capsys.readouterr().out
    _no_temporary_files(out)


@pytest.mark.parametrize("place", PLACES)
def test_sim_refuses_an_output_or_waveform_over_its_frames(place, tmp_path, capsys):
    frames = _frames(tmp_path / "seq" / "frames")
    base = ["sim", frames, "--stage", "der", "--quiet"]
    refused(base + ["--out", PLACES[place](frames)], capsys, tmp_path,
            message=MESSAGES[place])
    if place != "containing":           # a waveform is one file: inside or over a frame
        vcd = frames / "f00.png" if place == "equal" else frames / "w.vcd"
        refused(base + ["--vcd", vcd], capsys, tmp_path,
                message="is the input|is inside the input")


def test_sim_beside_its_frames(tmp_path, capsys):
    frames = _frames(tmp_path / "frames")
    before = tree_digest(frames)
    out = tmp_path / "der"
    assert main(["sim", str(frames), "--stage", "der", "--frames", "0:5", "--crop", "16x16",
                 "--out", str(out), "--quiet"]) == 0
    assert tree_digest(frames) == before
    assert sorted(p.name for p in out.iterdir()) == ["f02.der.npy", "f02.der.png"]
    assert np.load(out / "f02.der.npy").shape == (16, 16, 3)
    _no_temporary_files(out)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    root = tmp_path_factory.mktemp("scenes") / "near"
    assert main(["scene", "--out", str(root), "--name", "near_obstacle", "--width", "64",
                 "--height", "48", "--frames", "8", "--supersample", "1", "--quiet"]) == 0
    return root


@pytest.mark.parametrize("place", PLACES)
def test_obstacles_refuses_an_output_over_its_scene(place, scene, capsys):
    refused(["obstacles", scene, "--out", PLACES[place](scene), "--quiet"], capsys,
            scene.parent, message=MESSAGES[place])


@pytest.mark.parametrize("what", ["camera", "gt-masks"])
def test_obstacles_refuses_an_output_over_its_camera_or_masks(what, scene, tmp_path, capsys):
    if what == "camera":
        cam = tmp_path / "cam" / "camera.json"
        cam.parent.mkdir()
        cam.write_text((scene / "camera.json").read_text())
        argv = ["--camera", cam, "--out", cam.parent]
    else:
        argv = ["--json", "--gt-masks", scene / "masks", "--out", scene / "masks"]
    refused(["obstacles", scene, *argv, "--quiet"], capsys, scene.parent, tmp_path,
            message="contains the input|inside the input")


def test_obstacles_beside_its_scene(scene, tmp_path, capsys):
    before = tree_digest(scene)
    out = tmp_path / "result"
    assert main(["obstacles", str(scene), "--out", str(out), "--quiet"]) == 0
    assert tree_digest(scene) == before
    masks = [p.name for p in list_frames(out / "masks")]
    assert masks == ["frame0003.png", "frame0004.png"]
    assert load_grey(out / "masks" / masks[0]).shape == (48, 64)
    assert (out / "ego_motion.csv").read_text().startswith("frame,yaw_rad_per_frame")
    assert (out / "overlay.gif").exists() or (out / "overlay.mp4").exists()
    _no_temporary_files(out)


@pytest.mark.parametrize("place", PLACES)
def test_demo_refuses_an_output_over_the_bundled_data(place, capsys):
    refused(["demo", "--out", PLACES[place](BUNDLED["yosemite"]["dir"]), "--config", "paper"],
            capsys, DATA_DIR, message=MESSAGES[place])


def test_demo_beside_the_bundled_data(tmp_path, capsys):
    before = tree_digest(DATA_DIR)
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--config", "paper"]) == 0
    assert tree_digest(DATA_DIR) == before
    assert json.loads((out / "scores.json").read_text())[0]["config"] == "paper"
    assert (out / "yos9_paper_fixed.flo").exists()
    _no_temporary_files(out)


@pytest.mark.parametrize("command", [
    ["synth", "--stage", "obstacles"],
    ["pnr", "--stage", "obstacles"],
    ["package"],
])
@pytest.mark.parametrize("place", PLACES)
def test_hardware_commands_refuse_an_output_over_their_camera(command, place, tmp_path,
                                                              capsys):
    cam = tmp_path / "board" / "camera" / "camera.json"
    cam.parent.mkdir(parents=True)
    cam.write_text(json.dumps({"focal_px": 50.0, "cx": 31.5, "cy": 23.5, "height_m": 0.45,
                               "pitch_deg": 12.0}))
    out = {"equal": cam, "inside": cam / "x", "containing": cam.parent}[place]
    message = MESSAGES[place] + " file"
    refused([*command, "--width", "64", "--height", "48", "--camera", cam, "--out", out],
            capsys, tmp_path, message=message)


def test_a_negative_looking_value_is_the_option_s_value(tmp_path, capsys):
    out = tmp_path / "scene"
    assert main(["scene", "--out", str(out), "--box", "-0.5,2,0.3,0.3,0.3", "--frames", "1",
                 "--width", "16", "--height", "16", "--supersample", "1", "--quiet"]) == 0
    box = json.loads((out / "camera.json").read_text())["obstacles"][0]
    assert box["x_m"] == -0.5 and box["z_m"] == 2.0
    capsys.readouterr()
