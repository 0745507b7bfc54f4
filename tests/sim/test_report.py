"""The documentation's result tables are generated from the measurements' records."""

import json
import subprocess
from pathlib import Path

import pytest

from ridgeflow.sim import report, staleness
from ridgeflow.sim.errors import InputError

ROOT = report.find_root(Path(__file__).parent)


def test_every_table_in_the_docs_is_what_its_records_give():
    assert report.check_tables(ROOT) == []


def test_every_marker_names_a_table():
    import re
    for path in report._doc_paths(ROOT):
        for name in re.findall(r"<!-- results:([\w-]+) -->", path.read_text()):
            assert name in report.TABLES, f"{path}: unknown table {name}"


def test_unknown_table_is_an_error():
    with pytest.raises(ValueError, match="unknown results table 'nope'"):
        report.render_text("<!-- results:nope -->\nx\n<!-- /results:nope -->\n", ROOT)


def test_a_table_without_records_says_how_to_make_them(tmp_path):
    text = report.render_text("<!-- results:accuracy -->\n<!-- /results:accuracy -->\n",
                              results_dir=tmp_path)
    assert "not measured yet: run `ridgeflow report --run eval_yosemite_lownoise_fixed" in text
    assert "eval_yosemite_improved_fixed" in text and "bench_opencv" in text


def test_a_measurement_keeps_command_machine_versions_and_output(tmp_path):
    m = report.Measurement("eval_test", ("eval", "yosemite", "--json"))
    rec = report.run_measurement(m, ROOT, tmp_path)
    saved = json.loads((tmp_path / "eval_test.json").read_text())
    assert saved == rec
    assert rec["command"] == "ridgeflow eval yosemite --json" and rec["exit_status"] == 0
    assert "cores" in rec["machine"] and rec["versions"]["numpy"]
    assert rec["result"]["config"] == "paper" and 6 < rec["result"]["aae_deg"] < 7
    # and a table renders from it, naming the command
    for name in ("eval_yosemite_paper_fixed", "eval_yosemite_improved_fixed"):
        (tmp_path / f"{name}.json").write_text(json.dumps(rec))
    text = report.render_text("<!-- results:headline -->\n<!-- /results:headline -->\n",
                              results_dir=tmp_path)
    assert "(not measured yet" not in text and "`ridgeflow eval yosemite --json`" in text


def test_every_measurement_is_a_command_that_exists():
    from ridgeflow.sim.cli.main import build_parser
    parser = build_parser()
    for m in report.MEASUREMENTS.values():
        if m.argv[0] == "./tasks":
            assert m.argv[1] in ("demo", "test")
            continue
        args = parser.parse_args(list(m.argv))
        assert callable(args.func), m.command


# -- where the report works ---------------------------------------------------------------

def test_the_checkout_is_found_from_a_folder_inside_it():
    assert report.find_root(ROOT / "docs" / "results") == ROOT


def test_outside_a_checkout_is_one_error_that_says_what_to_do(tmp_path):
    with pytest.raises(InputError, match=r"is not inside a git checkout of ridgeflow; run "
                                         r"ridgeflow report from the checkout or give --root"):
        report.find_root(tmp_path)


def test_a_git_tree_that_is_not_ridgeflow_is_refused(tmp_path):
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    with pytest.raises(InputError, match=r"is not a ridgeflow checkout \(no README.md and docs/\)"):
        report.find_root(tmp_path)


def test_the_command_outside_a_checkout_exits_2_with_one_line(tmp_path):
    import sys
    out = subprocess.run([sys.executable, "-m", "ridgeflow.sim.cli", "report", "--check"],
                         cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.strip().splitlines() == [
        f"ridgeflow: error: {tmp_path} is not inside a git checkout of ridgeflow; run "
        f"ridgeflow report from the checkout or give --root DIR"]


# -- provenance lines ---------------------------------------------------------------------

@pytest.mark.parametrize("raw, text", [
    ("g++ (Debian 12.2.0-14+deb12u1) 12.2.0", "12.2.0 (Debian 12.2.0-14+deb12u1)"),
    ("Icarus Verilog version 11.0 (stable) ()", "11.0 (stable)"),
    ("Verilator 5.006 2023-01-22 rev (Debian 5.006-3)", "5.006 2023-01-22 rev (Debian 5.006-3)"),
    ("0.5.10", "0.5.10"),
])
def test_a_version_drops_the_tools_own_name(raw, text):
    assert report._version_text(raw) == text


def _record(command, machine, date, commit, **versions):
    return {"command": command, "machine": machine, "date": date,
            "versions": {"ridgeflow": commit, **versions}}


def test_the_provenance_names_each_machine_apart_and_each_tool_once():
    footer = report._footer([
        _record("ridgeflow a", "x86_64, 2 cores, AMD EPYC", "2026-12-24", "1111111",
                **{"g++": "g++ (Debian 12.2.0-14) 12.2.0", "iverilog": "Icarus Verilog version 11.0 (stable) ()"}),
        _record("ridgeflow b", "x86_64, 2 cores, Intel Xeon", "2026-12-21", "2222222",
                **{"g++": "g++ (Debian 12.2.0-14) 12.2.0"}),
        _record("ridgeflow c", "x86_64, 2 cores, AMD EPYC", "2026-12-23", "3333333"),
    ])
    assert ("On x86_64, 2 cores, AMD EPYC (shared), 2026-12-23 to 2026-12-24: "
            "`ridgeflow a` (at 1111111); `ridgeflow c` (at 3333333).") in footer
    assert "On x86_64, 2 cores, Intel Xeon (shared), 2026-12-21: `ridgeflow b` (at 2222222)." in footer
    assert " / " not in footer
    assert "Tools: g++ 12.2.0 (Debian 12.2.0-14); iverilog 11.0 (stable)." in footer
    assert footer.count("g++") == 1 and "()" not in footer


def test_the_headline_names_the_scarcest_resource(tmp_path):
    def use(used, total):
        return {"used": used, "total": total, "percent": 100 * used / total}
    result = {"utilisation": {"luts": use(47, 100), "ffs": use(49, 100),
                              "dsp": {**use(23, 100), "cell": "DSP48"},
                              "bram": {**use(60, 100), "unit": "RAMB16"}}}
    (tmp_path / "synth_sensor_xc4vfx60_paper.json").write_text(json.dumps(
        {**_record("ridgeflow synth", "m", "2026-12-24", "1111111"), "result": result}))
    text = report.render_text("<!-- results:headline -->\n<!-- /results:headline -->\n",
                              tmp_path)
    assert "| RAMB16 60.0 % (its scarcest resource), flip-flops 49.0 % |" in text


# -- stale records ------------------------------------------------------------------------

def _git(repo, *args):
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True,
                          text=True).stdout.strip()


@pytest.fixture
def checkout(tmp_path):
    """A small git checkout: README.md with the headline table, docs/, one module."""
    repo = tmp_path / "repo"
    (repo / "docs" / "results").mkdir(parents=True)
    (repo / "golden").mkdir()
    (repo / "golden" / "model.py").write_text('"""The model."""\n\n\ndef f(x):\n    return x + 1\n')
    (repo / "README.md").write_text("<!-- results:headline -->\n<!-- /results:headline -->\n")
    _git(repo.parent, "init", "-q", str(repo))
    for k, v in (("user.email", "t@example.com"), ("user.name", "t")):
        _git(repo, "config", k, v)
    _git(repo, "add", ".")
    _git(repo, "commit", "-q", "-m", "first")
    return repo


def _measured_at(repo, commit):
    rec = {**_record("ridgeflow eval yosemite --model fixed --config paper --json", "m",
                     "2026-12-24", commit), "result": {"aae_deg": 6.0}}
    for name in ("eval_yosemite_paper_fixed", "eval_yosemite_improved_fixed"):
        (repo / "docs" / "results" / f"{name}.json").write_text(json.dumps(rec))


def test_a_record_is_current_until_the_code_it_measures_changes(checkout):
    head = _git(checkout, "rev-parse", "--short", "HEAD")
    rec = {"versions": {"ridgeflow": head}}
    assert report_current(checkout, rec)
    # a docstring and a comment are not code
    (checkout / "golden" / "model.py").write_text(
        '"""The model, described better."""\n\n\ndef f(x):\n    # one more\n    return x + 1\n')
    assert report_current(checkout, rec)
    (checkout / "golden" / "model.py").write_text('"""The model."""\n\n\ndef f(x):\n    return x + 2\n')
    verdict = staleness.record_staleness(checkout, rec, ["golden"])
    assert verdict.stale and verdict.reason == f"measured at {head}; changed since: golden/model.py"
    # committed, the change still postdates the record; "+changes" records count from their base
    _git(checkout, "commit", "-q", "-am", "second")
    assert staleness.record_staleness(checkout, {"versions": {"ridgeflow": head + "+changes"}},
                                      ["golden"]).stale
    assert report_current(checkout, {"versions": {"ridgeflow": _git(checkout, "rev-parse", "HEAD")}})


def report_current(repo, rec):
    return not staleness.record_staleness(repo, rec, ["golden"]).stale


def test_a_record_of_an_unknown_commit_or_none_is_stale(checkout):
    assert staleness.record_staleness(checkout, {"versions": {"ridgeflow": "abcdef1"}},
                                      ["golden"]).reason == \
        "its commit abcdef1 is not in this checkout"
    assert staleness.record_staleness(checkout, {"versions": {}}, ["golden"]).reason == \
        "the record names no commit"


def test_check_names_the_stale_row_and_the_command_that_remeasures_it(checkout, monkeypatch):
    monkeypatch.setattr(report, "measurement_paths", lambda m, root: ["golden"])
    _measured_at(checkout, _git(checkout, "rev-parse", "--short", "HEAD"))
    assert report.stale_rows(checkout) == []
    (checkout / "golden" / "model.py").write_text("def f(x):\n    return x - 1\n")
    rows = report.stale_rows(checkout)
    assert len(rows) == 2 and rows[0] == (
        f"stale: README.md, table headline, row eval_yosemite_improved_fixed (ridgeflow eval "
        f"yosemite --model fixed --config paper --json): measured at "
        f"{_git(checkout, 'rev-parse', '--short', 'HEAD')}; changed since: golden/model.py; "
        f"re-run it with `ridgeflow report --run eval_yosemite_improved_fixed`")


def test_what_a_measurement_depends_on_is_its_commands_code():
    paths = report.measurement_paths(report.MEASUREMENTS["eval_yosemite_paper_fixed"], ROOT)
    assert "sim/cli/cmd_eval.py" in paths and "sim/evaluation.py" in paths
    assert "golden/flow/model.py" in paths and "golden/data" in paths
    assert "sim/report.py" not in paths and "sim/cli/cmd_pnr.py" not in paths
    assert "tests" in report.measurement_paths(report.MEASUREMENTS["tasks_test"], ROOT)


def test_a_measurements_module_is_the_one_its_command_runs():
    from ridgeflow.sim.cli.main import build_parser
    parser = build_parser()
    for m in report.MEASUREMENTS.values():
        argv = ["demo", "--out", "x"] if m.argv[0] == "./tasks" else list(m.argv)
        assert parser.parse_args(argv).func.__module__ == m.module, m.name


def test_every_path_a_measurement_depends_on_exists():
    for m in report.MEASUREMENTS.values():
        for p in report.measurement_paths(m, ROOT):
            assert (ROOT / p).exists(), f"{m.name}: {p}"
