"""Bad output folders, files and options: one line ``ridgeflow: error: ...``, exit status 2,
and before any long work starts."""

from __future__ import annotations

import pytest

from ridgeflow.sim.cli.main import main


def _run(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:          # argparse's own errors
        rc = exc.code
    captured = capsys.readouterr()
    return rc, [ln for ln in captured.err.splitlines() if ln.strip()]


@pytest.fixture
def blocked(tmp_path):
    """A path whose parent is a file: no folder can be made there."""
    f = tmp_path / "a_file"
    f.write_text("x")
    return f / "sub"


@pytest.mark.parametrize("argv, message", [
    (["demo", "--out", "{blocked}", "--config", "paper"], "cannot create the output folder"),
    (["flow", "translating_tree", "--out", "{blocked}", "--quiet"],
     "cannot create the output folder"),
    (["sim", "yosemite", "--stage", "der", "--crop", "32x24", "--frames", "0:6", "--quiet",
      "--out", "{blocked}"], "cannot create the output folder"),
    (["sim", "yosemite", "--stage", "der", "--crop", "32x24", "--frames", "0:6", "--quiet",
      "--vcd", "{blocked}/w.vcd"], "cannot create the waveform folder"),
    (["export", "--stage", "der", "--width", "32", "--height", "16", "--out", "{blocked}"],
     "cannot write"),
    (["build", "--device", "xc4vfx60", "--out", "{blocked}"], "cannot create the plan folder"),
    (["synth", "--stage", "der", "--width", "32", "--height", "16", "--out", "{blocked}"],
     "cannot create the output folder"),
    (["scene", "--out", "{blocked}", "--name", "straight", "--frames", "2", "--quiet"],
     "cannot write scene straight"),
    (["eval", "yosemite", "--gt", "{tmp}/missing.flo"],
     "cannot read ground truth .*missing.flo: No such file or directory"),
    (["eval", "translating_tree"], "the bundled translating_tree has no ground truth"),
    (["eval", "{tmp}"], "--gt FILE.flo and --at FRAME are required"),
    (["flow", "{tmp}/nothing", "--out", "{tmp}/o"], "no such frame directory or video file"),
    (["compare", "{tmp}/missing.vcd", "yosemite"], "no waveform"),
    (["synth", "--stage", "bogus"], "synth: argument --stage: invalid choice"),
    (["sim", "yosemite", "--stage", "der", "--stall", "1.5"], "--stall must be in"),
    (["export", "--stage", "der", "--data-width", "128"], "--data-width applies to"),
    (["nonesuch"], "argument COMMAND: invalid choice"),
])
def test_one_error_line_and_status_2(argv, message, blocked, tmp_path, capsys):
    import re
    argv = [a.format(blocked=blocked, tmp=tmp_path) for a in argv]
    rc, err = _run(argv, capsys)
    assert rc == 2, err
    assert len(err) == 1, err
    assert err[0].startswith("ridgeflow: error: ")
    assert re.search(message, err[0]), err[0]


def _subparsers():
    import argparse
    from ridgeflow.sim.cli.main import build_parser
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def test_every_option_has_help_in_plain_text():
    missing, markup = [], []
    for name, sub in _subparsers().items():
        texts = [sub.description or ""]
        for action in sub._actions:
            if action.dest == "help":
                continue
            if not action.help:
                missing.append(f"{name} {'/'.join(action.option_strings) or action.dest}")
            texts.append(action.help or "")
        markup += [f"{name}: {t[:60]}" for t in texts if "``" in t or ":func:" in t
                   or ":mod:" in t or ":class:" in t]
    assert not missing, "options without help: " + ", ".join(missing)
    assert not markup, "RST markup in help: " + "; ".join(markup)
