"""ridgeflow sim on the pysim backend: the issue's acceptance runs and error paths."""

import json

import numpy as np
import pytest

from ridgeflow.sim.cli.main import main
from ridgeflow.golden.flow.config import get_config
from ridgeflow.hdl.flow.ridge import min_width

PAPER_MIN_WIDTH = min_width(get_config("paper"))


def sim_json(capsys, *argv):
    rc = main(["sim", *argv, "--json", "--quiet"])
    out = json.loads(capsys.readouterr().out)
    return rc, out


KEYS = ("stage", "backend", "config", "input_frames", "frames", "pixels", "cycles",
        "pixels_per_clock", "input_stall_cycles", "mismatches", "sim_cycles_per_s")


def test_der_yosemite_crop_bit_exact_at_full_rate(capsys):
    rc, r = sim_json(capsys, "yosemite", "--stage", "der", "--backend", "pysim",
                     "--crop", "64x48", "--frames", "4:11")
    assert rc == 0 and all(k in r for k in KEYS)
    assert r["mismatches"] == 0 and r["frames"] == 3 and r["input_frames"] == 7
    assert r["input_stall_cycles"] == 0 and r["pixels_per_clock"] >= 0.99
    assert r["pixels"] == 7 * 64 * 48
    assert 2 <= r["latency_lines"] < 3


def test_der_yosemite_crop_with_stalls(capsys, tmp_path):
    rc, r = sim_json(capsys, "yosemite", "--stage", "der", "--crop", "64x48+10+150",
                     "--frames", "5:11", "--stall", "0.3", "--seed", "4",
                     "--out", str(tmp_path))
    assert rc == 0 and r["mismatches"] == 0 and r["frames"] == 2
    names = sorted(p.name for p in tmp_path.glob("*.npy"))
    assert names == ["yos10.der.npy", "yos9.der.npy"]
    d = np.load(tmp_path / "yos9.der.npy")
    assert d.shape == (48, 64, 3) and d.dtype == np.int8 and np.abs(d).max() > 10


@pytest.mark.slow
def test_flow_core_yosemite_crop(capsys):
    # a frame a little wider than the narrowest one the row feedback takes (27), a few
    # rows: Amaranth's simulator runs the whole flow core at a few hundred cycles per second
    rc, r = sim_json(capsys, "yosemite", "--stage", "flow", "--crop", "32x20",
                     "--frames", "4:11")
    assert rc == 0 and r["mismatches"] == 0 and r["frames"] == 1
    assert r["input_stall_cycles"] == 0 and r["pixels_per_clock"] >= 0.99


def test_error_paths(capsys):
    def err(*argv):
        assert main(["sim", *argv]) == 2
        return capsys.readouterr().err
    assert "--crop must be WxH" in err("yosemite", "--stage", "der", "--crop", "64by48")
    assert "--frames must be A:B" in err("yosemite", "--stage", "der", "--frames", "4-11")
    assert "crop 400x48 is larger" in err("yosemite", "--stage", "der", "--crop", "400x48")
    assert "needs at least 5 frames" in err("yosemite", "--stage", "der", "--frames", "0:3")
    assert f"narrower than the flow pipeline's minimum width {PAPER_MIN_WIDTH}" in err(
        "yosemite", "--stage", "flow", "--crop", "16x16")
    assert "--stall must be in [0, 1)" in err("yosemite", "--stage", "der", "--stall", "1")


def test_verilator_der_and_vcd_round_trip(capsys, tmp_path):
    vcd = tmp_path / "der.vcd"
    rc, r = sim_json(capsys, "yosemite", "--stage", "der", "--backend", "verilator",
                     "--crop", "40x24", "--frames", "6:12", "--stall", "0.3", "--seed", "2",
                     "--vcd", str(vcd))
    assert rc == 0 and r["mismatches"] == 0 and r["frames"] == 2
    rc, p = sim_json(capsys, "yosemite", "--stage", "der", "--backend", "pysim",
                     "--crop", "40x24", "--frames", "6:12", "--stall", "0.3", "--seed", "2")
    for k in ("cycles", "pixels", "input_stall_cycles", "latency_clocks"):
        assert r[k] == p[k], k
    assert main(["compare", str(vcd), "yosemite", "--json"]) == 0
    c = json.loads(capsys.readouterr().out)
    assert c["mismatches"] == 0 and c["frames"] == 6


def test_verilator_progress_bar_reaches_the_end(capsys, tmp_path):
    """The Verilator backend reports progress to the bar (it stayed at 0 %), and the bar
    says that the model is being built until the simulation reports; then the summary."""
    from ridgeflow.sim.cli.cmd_sim import BUILD_NOTE
    rc = main(["sim", "yosemite", "--stage", "der", "--backend", "verilator", "--crop",
               "40x24", "--frames", "6:12", "--stall", "0.3", "--seed", "2",
               "--vcd", str(tmp_path / "der.vcd")])
    out, err = capsys.readouterr()
    assert rc == 0
    assert out.startswith("der (paper, verilator): 2 frames, 0 mismatches, ")
    states = [s for s in err.replace("\n", "\r").split("\r") if s.startswith("sim der")]
    assert BUILD_NOTE in states[0] and "0/5760" in states[0]
    assert "100%" in states[-1] and "5760/5760" in states[-1]
    assert BUILD_NOTE not in states[-1]


def test_compare_detects_a_corrupted_vcd(capsys, tmp_path):
    from ridgeflow.sim.harness.vcd_compare import load_sidecar, read_vcd_header
    vcd = tmp_path / "der.vcd"
    rc, r = sim_json(capsys, "yosemite", "--stage", "der", "--backend", "pysim",
                     "--crop", "30x12", "--frames", "6:11", "--vcd", str(vcd))
    assert rc == 0
    assert main(["compare", str(vcd), "yosemite", "--json"]) == 0
    capsys.readouterr()
    side = load_sidecar(vcd)
    with open(vcd) as fp:
        code = read_vcd_header(fp)[side["signals"]["data"]][0]
    lines = vcd.read_text().splitlines()
    changes = [i for i, ln in enumerate(lines) if ln.startswith("b") and ln.endswith(" " + code)]
    for i in changes[len(changes) // 2:]:          # flip bit 0 of the later output data
        bits, ident = lines[i][1:].split(" ")
        lines[i] = "b" + bits[:-1] + ("1" if bits[-1] == "0" else "0") + " " + ident
    vcd.write_text("\n".join(lines) + "\n")
    assert main(["compare", str(vcd), "yosemite", "--json"]) == 1
    c = json.loads(capsys.readouterr().out)
    assert c["mismatches"] >= 1 and c["first_mismatches"][0]["frame"] >= 4
