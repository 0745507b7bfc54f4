"""The whole sensor in Verilator with the C++ AXI4 memory (``ridgeflow sim --stage sensor``).

One small sensor (192x48 frames: rows longer than the obstacle pipeline's per-row
solver step, about 162 clocks, so the sensor keeps one pixel per clock) is built once into the Verilator cache (``$RIDGEFLOW_CACHE_DIR/verilator``, like the other models:
about 20-60 s the first time, nothing afterwards); each run of 9 Yosemite frames
takes a second or two.  With the obstacle pipeline in the sensor its mask stream
is compared with the golden model as well.
"""

import json
import shutil

import pytest

from ridgeflow.sim.cli.main import main
from ridgeflow.sim.harness.sensor_run import (MASK_PORTS, SENSOR_HARNESS, check_sensor_parameters,
                                              frame_counts)

needs_tools = pytest.mark.skipif(
    not all(shutil.which(t) for t in ("verilator", "g++", "make")),
    reason="verilator, g++ or make missing")

# 192 pixels per row: longer than the obstacle solver's step (about 162 clocks per floor
# row), so the whole sensor can take one pixel per clock.
W = 192
RUN = ["sim", "yosemite", "--stage", "sensor", "--backend", "verilator", "--crop", f"{W}x48",
       "--frames", "0:9", "--json", "--quiet"]


def sensor_json(capsys, *argv):
    rc = main([*RUN, *argv])
    return rc, json.loads(capsys.readouterr().out)


def assert_one_figure_per_fact(r):
    """Every count and aggregate of a sensor run's JSON agrees with the lists it
    summarises."""
    n = r["input_frames"]
    assert r["flow_frames"] == r["frames"]
    assert r["flow_frames"] + r["startup_frames"] == n
    assert len(r["frame_pixels_per_clock"]) == n
    assert r["min_frame_pixels_per_clock"] == min(r["frame_pixels_per_clock"])
    assert r["pixels"] == n * r["width"] * r["height"]
    if r["has_mask"]:
        assert r["mask_frames"] == n and r["mask_outputs"] == r["pixels"]
        assert 0 <= r["mask_valid_frames"] <= r["mask_frames"]
        assert r["registers"]["frames_mask"] == r["mask_frames"]
    assert r["registers"]["frames_in"] == n


def test_frame_counts_summarise_their_lists():
    """The minimum is the list's (its first frame included), the flow and start-up
    frames add up to the input frames the lists have an entry for."""
    expected = {0: None, 1: None, 2: "flow", 3: "flow"}
    c = frame_counts(expected, [10, 120, 220, None], [109, 219, 319, None], [99, 100, 100, 0])
    assert c["frame_pixels_per_clock"] == [0.99, 1.0, 1.0, 0.0]
    assert c["min_frame_pixels_per_clock"] == 0.0
    assert c["input_frames"] == 4 and c["frames"] == c["flow_frames"] == 2
    assert c["startup_frames"] == 2
    c = frame_counts({0: None, 1: "flow"}, [0, 1002], [1000, 2001], [1000, 1000])
    assert c["frame_pixels_per_clock"] == [0.999, 1.0]
    assert c["min_frame_pixels_per_clock"] == 0.999


@needs_tools
@pytest.mark.parametrize("argv", [
    [],
    ["--stall", "0.3", "--seed", "3", "--mem-latency", "100", "--mem-stall", "0.2"],
], ids=["clean", "stalls"])
def test_sensor_bit_exact(capsys, argv):
    rc, r = sensor_json(capsys, *argv)
    assert r["mismatches"] == 0 and rc == 0, r["first_mismatches"]
    assert r["frames"] == 3 and r["startup_frames"] == 6 and r["input_frames"] == 9
    assert_one_figure_per_fact(r)
    assert r["pixels"] == 9 * W * 48 and r["errors"] == []
    assert r["registers"]["frames_in"] == r["registers"]["frames_flow"] == 9
    # The sensor has the obstacle pipeline: its mask stream is there and compared.
    assert r["has_mask"] is True and r["camera"] is not None
    assert r["mask_mismatches"] == 0 and r["flow_mismatches"] == 0
    assert r["mask_frames"] == 9 and r["mask_outputs"] == r["pixels"]
    assert r["registers"]["frames_mask"] == 9
    assert r["data_width"] == 256 and r["burst_beats"] == 16
    assert r["mem_ar"] > 0 and r["mem_aw"] > 0 and r["mem_max_reads"] <= r["mem_outstanding"]
    if not argv:
        assert r["mem_latency"] == 32 and r["mem_outstanding"] == 8
        # The obstacle pipeline costs a clock or so per row at this width (the memory
        # alone keeps 1.0 after the first frame).
        assert r["min_frame_pixels_per_clock"] >= 0.98
        assert r["pixels_per_clock"] > 0.95
        assert r["status_flags"] == []
    else:
        assert r["mem_latency"] == 100 and r["stall"] == 0.3
        assert 0.5 < r["pixels_per_clock"] < 0.75 and r["input_stall_cycles"] > 0


@needs_tools
def test_sensor_at_128_bits_keeps_one_pixel_per_clock(capsys):
    """14 bytes read and 6 written per pixel (raw, derivative and vote-history stores)
    through a 128-bit port: the shared FIFOs and two staged write beats keep the rate (one
    staged beat let W carry only half a beat per clock: 0.90)."""
    rc, r = sensor_json(capsys, "--data-width", "128")
    assert rc == 0 and r["mismatches"] == 0 and r["data_width"] == 128
    assert r["has_mask"] is True and r["mask_mismatches"] == 0 and r["mask_frames"] == 9
    assert_one_figure_per_fact(r)
    assert r["min_frame_pixels_per_clock"] >= 0.98
    assert r["status_flags"] == []


@pytest.mark.parametrize("argv, message", [
    (["--mem-latency", "-1"], "--mem-latency must be a non-negative integer (clocks), not -1"),
    (["--mem-outstanding", "0"], "--mem-outstanding must be a positive integer (bursts), not 0"),
    (["--mem-stall", "1"], "--mem-stall must be in [0, 1), not 1.0"),
    (["--data-width", "96"], "--data-width must be 64, 128, 256 or 512, not 96"),
    (["--frames", "0:5"], "stage sensor of 'paper' needs at least 7 frames for one output, "
                          "got 5"),
])
def test_sensor_parameter_errors(capsys, argv, message):
    assert main([*RUN, *argv]) == 2
    assert f"ridgeflow: error: {message}\n" == capsys.readouterr().err


def test_sensor_option_errors(capsys):
    base = ["sim", "yosemite", "--crop", "64x48", "--frames", "0:9", "--quiet"]
    assert main([*base, "--stage", "sensor"]) == 2
    assert "--stage sensor runs on --backend verilator only" in capsys.readouterr().err
    assert main([*base, "--stage", "der", "--mem-latency", "4", "--data-width", "128"]) == 2
    assert ("ridgeflow: error: --mem-latency, --data-width apply to --stage sensor only"
            in capsys.readouterr().err)


@pytest.mark.parametrize("kwargs, message", [
    (dict(mem_latency=-1), r"mem_latency must be an integer in \[0, 1000000\] clocks, not -1"),
    (dict(mem_latency=2.5), r"mem_latency must be an integer in \[0, 1000000\] clocks, not 2.5"),
    (dict(mem_outstanding=0), r"mem_outstanding must be an integer in \[1, 1024\] bursts, not 0"),
    (dict(mem_stall=-0.1), r"mem_stall must be in \[0, 1\), not -0.1"),
    (dict(data_width=32), r"data_width must be 64, 128, 256 or 512, not 32"),
])
def test_sensor_parameters_are_checked(kwargs, message):
    args = dict(data_width=256, mem_latency=32, mem_outstanding=8, mem_stall=0.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        check_sensor_parameters(**args)


def test_mask_stream_is_detected_from_the_ports():
    ports = {"clk": ("input", 1), "rst": ("input", 1),
             "s_axis_video_tdata": ("input", 8), "s_axis_video_tuser": ("input", 1),
             "s_axis_video_tlast": ("input", 1), "s_axis_video_tvalid": ("input", 1),
             "s_axis_video_tready": ("output", 1),
             "m_axis_flow_tdata": ("output", 40), "m_axis_flow_tuser": ("output", 1),
             "m_axis_flow_tlast": ("output", 1), "m_axis_flow_tvalid": ("output", 1),
             "m_axis_flow_tready": ("input", 1), "m_axi_arvalid": ("output", 1),
             "m_axi_rdata": ("input", 128), "m_axi_wdata": ("output", 128),
             "s_axi_ctrl_awvalid": ("input", 1), "s_axi_ctrl_rdata": ("output", 32)}
    SENSOR_HARNESS.check_ports(ports, "top")
    assert SENSOR_HARNESS.defines(ports) == {"RF_HAS_MASK": 0, "RF_AXI_DATA_BYTES": 16}
    with_mask = dict(ports, **{p: ("output", 8 if p.endswith("tdata") else 1)
                               for p in MASK_PORTS})
    with_mask["m_axis_mask_tready"] = ("input", 1)
    SENSOR_HARNESS.check_ports(with_mask, "top")
    assert SENSOR_HARNESS.defines(with_mask)["RF_HAS_MASK"] == 1
    del with_mask["m_axis_mask_tlast"]
    with pytest.raises(ValueError, match="module top has a partial mask stream: no "
                                         "m_axis_mask_tlast"):
        SENSOR_HARNESS.check_ports(with_mask, "top")
    with pytest.raises(ValueError, match="module top has no output port m_axis_flow_tdata"):
        SENSOR_HARNESS.check_ports({k: v for k, v in ports.items()
                                    if k != "m_axis_flow_tdata"}, "top")


def test_the_export_cache_key_covers_the_register_map():
    """The hardware reads registers.rdl at elaboration: an edit there must re-export."""
    from ridgeflow.hdl.sensor.register_map import RDL_PATH
    from ridgeflow.sim.harness.sensor_run import _export_sources
    sources = _export_sources()
    assert RDL_PATH in sources
    assert all(p.suffix in (".py", ".rdl") for p in sources)


@needs_tools
@pytest.mark.parametrize("family,seed", [("clutter", 3), ("noise", 1), ("geometry", 6)])
def test_sensor_bit_exact_on_family_scenes_with_stalls(capsys, tmp_path, family, seed):
    """Frames of the obstacle benchmark's scene families (textures, camera noise and
    flicker, obstacles), through the whole sensor with input gaps, output back-pressure
    and a slow, stalling memory: flow and masks bit for bit.  96 rows, so that the
    masks have valid pixels after the flow core's border (the sensor's default camera
    is not the scene's, so they have no obstacle pixels here: the Yosemite runs above
    have tens of thousands; tests/hdl/obstacle compares busy masks on these families)."""
    import cv2
    from ridgeflow.golden.obstacle.families import draw_scene
    from ridgeflow.golden.obstacle.scene import render_image
    p = draw_scene(family, seed, width=W, height=96, frames=10, supersample=1)
    for t in range(p.frames):
        cv2.imwrite(str(tmp_path / f"frame{t:04d}.png"), render_image(p, t))
    rc = main(["sim", str(tmp_path), "--stage", "sensor", "--backend", "verilator",
               "--json", "--quiet", "--stall", "0.3", "--seed", str(seed),
               "--mem-latency", "100", "--mem-stall", "0.2"])
    r = json.loads(capsys.readouterr().out)
    assert rc == 0 and r["mismatches"] == 0, r["first_mismatches"]
    assert r["has_mask"] is True and r["mask_frames"] == 10 and r["mask_mismatches"] == 0
    assert r["input_frames"] == 10 and r["input_stall_cycles"] > 0
    assert r["mask_valid_pixels"] > 10000 and r["flow_mismatches"] == 0


@needs_tools
def test_sensor_range_guard_bit_exact(capsys, tmp_path):
    """A texture moving 11 px/frame through the sensor: the ``clamped`` bit (33) of every
    flow word and the ``flow_clamped`` register (read over AXI4-Lite after the run) as
    the integer model; the JSON's clamped share and the warning on stderr."""
    import cv2
    import numpy as np
    from ridgeflow.golden.io.images import save_grey_png
    rng = np.random.default_rng(5)
    base = cv2.GaussianBlur(rng.uniform(0, 255, (248, W + 200)), (0, 0), 6.0)
    base = (base - base.min()) / np.ptp(base) * 230 + 10
    frames = tmp_path / "fast"
    frames.mkdir()
    for k in range(9):
        f = cv2.warpAffine(base, np.float32([[1, 0, 11.0 * k - 100], [0, 1, -100]]), (W, 48))
        save_grey_png(frames / f"f{k}.png", np.clip(f, 0, 255).astype(np.uint8))
    rc = main(["sim", str(frames), "--stage", "sensor", "--backend", "verilator",
               "--stall", "0.2", "--seed", "2", "--json", "--quiet"])
    out, err = capsys.readouterr()
    r = json.loads(out)
    assert r["mismatches"] == 0 and rc == 0, r["first_mismatches"]
    assert r["frames"] == 3 and r["register_mismatches"] == 0
    assert r["registers"]["flow_clamped"] == r["flow_clamped_expected"] > 0.05 * W * 48
    assert r["clamped_share"] > 0.05
    assert sum(line.startswith("ridgeflow: warning: the flow core clamped")
               for line in err.splitlines()) == 1
