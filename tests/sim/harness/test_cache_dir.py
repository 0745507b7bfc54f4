"""The caches' folder: RIDGEFLOW_CACHE_DIR, else build/ of the working directory."""

import os
from pathlib import Path

from ridgeflow.sim.harness import verilator_backend as vb
from ridgeflow.sim.harness.cache_dir import CACHE_ENV, cache_dir
from ridgeflow.sim.harness.sensor_run import sensor_verilog_file


def test_cache_dir_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    assert cache_dir("verilator") == tmp_path / "verilator"
    assert vb._build_dir(None) == tmp_path / "verilator"
    assert vb._build_dir(tmp_path / "mine") == tmp_path / "mine"    # an explicit folder wins
    monkeypatch.delenv(CACHE_ENV)
    assert cache_dir("verilator") == Path("build") / "verilator"
    monkeypatch.setenv(CACHE_ENV, "")
    assert cache_dir("obstacle-bench") == Path("build") / "obstacle-bench"


def test_the_tests_cache_outside_the_source_tree(cache_from_user):
    """tests/conftest.py sets the variable (unless it is set): nothing the tests build
    lands in the checkout."""
    root = Path(__file__).resolve().parents[3]
    cache = cache_dir("verilator").resolve()
    if cache_from_user:
        assert cache == Path(os.environ[CACHE_ENV]).expanduser().resolve() / "verilator"
    else:
        assert cache.is_absolute() and root not in cache.parents


def test_exported_verilog_goes_to_the_cache(tmp_path, monkeypatch):
    """The sensor's Verilog is exported into the Verilator cache's src/ by default."""
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    calls = []

    def fake_export(name, directory, *args, **kwargs):
        calls.append(Path(directory))
        out = Path(directory) / f"{name}.v"
        out.write_text("// fake\n")
        return [out]

    import ridgeflow.sim.toolchain.export_sensor as es
    monkeypatch.setattr(es, "export_sensor", fake_export)
    from ridgeflow.golden.flow.config import CONFIGS
    path, _ = sensor_verilog_file(CONFIGS["paper"], 32, 24, 128)
    assert path.parent == tmp_path / "verilator" / "src" and path.read_text() == "// fake\n"
    assert calls and calls[0].parent == tmp_path / "verilator" / "src"
