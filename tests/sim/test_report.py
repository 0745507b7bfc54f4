"""The documentation's result tables are generated from the measurements' records."""

import json

import pytest

from ridgeflow.sim import report


def test_every_table_in_the_docs_is_what_its_records_give():
    assert report.check_tables() == []


def test_every_marker_names_a_table():
    import re
    for path in report._doc_paths(report.REPO_ROOT):
        for name in re.findall(r"<!-- results:([\w-]+) -->", path.read_text()):
            assert name in report.TABLES, f"{path}: unknown table {name}"


def test_unknown_table_is_an_error():
    with pytest.raises(ValueError, match="unknown results table 'nope'"):
        report.render_text("<!-- results:nope -->\nx\n<!-- /results:nope -->\n")


def test_a_table_without_records_says_how_to_make_them(tmp_path):
    text = report.render_text("<!-- results:accuracy -->\n<!-- /results:accuracy -->\n",
                              results_dir=tmp_path)
    assert "not measured yet: run `ridgeflow report --run eval_yosemite_improved_fixed" in text


def test_a_measurement_keeps_command_machine_versions_and_output(tmp_path):
    m = report.Measurement("eval_test", ("eval", "yosemite", "--json"))
    rec = report.run_measurement(m, tmp_path)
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
