"""A planted API key never reaches a file, a log, stdout or a report: build, ask, eval and demo are
run with it (as a flag, as ``--api-key=…``, abbreviated, and in the environment) and everything they
print or write is searched for it."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

from metamemory import redact
from metamemory.cli import main
from metamemory.eval.base import Case
from metamemory.eval.datasets.base import Dataset
from recording_fixtures import write_corridor_captions

KEY = "sk-PLANTED-secret-0123456789abcdef"


@pytest.fixture(autouse=True)
def _fresh_registry():
    redact.forget_secrets()
    yield
    redact.forget_secrets()


def _files_containing(root: Path, needle: str) -> list[Path]:
    hits = []
    for path in root.rglob("*"):
        if path.is_file() and needle.encode() in path.read_bytes():
            hits.append(path)
    return hits


def _captions(tmp_path: Path) -> Path:
    return write_corridor_captions(tmp_path / "captions.json", n=20)


def test_build_ask_and_eval_never_write_or_print_the_key(tmp_path, capsys, caplog, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", KEY + "-env")
    mem, out = tmp_path / "mem", tmp_path / "eval-out"
    fake = ["--embedder", "fake:hash-64"]
    assert main(["build", str(_captions(tmp_path)), "--memory", str(mem), *fake, "--api-key", KEY]) == 0
    question = "Where is the red vending machine?"
    assert main(["ask", question, "--memory", str(mem), *fake, f"--api-key={KEY}", "--json"]) == 0
    assert main(["ask", question, "--memory", str(mem), *fake, "--api", KEY]) == 0
    cases = Dataset("planted", "cases", [Case("q1", "basic", question, (10.0, 0.0), dataset="planted")])
    dataset = cases.save(tmp_path / "cases.json")
    argv = ["eval", "--dataset", str(dataset), "--memory", str(mem), "--methods", "meta-memory,remembr"]
    assert main([*argv, "--out", str(out), *fake, "--api-key", KEY]) == 0
    printed = capsys.readouterr()
    report = (out / "report.md").read_text()
    assert "--api-key '***'" in report  # the reproducing command is still there, masked
    for text in (printed.out, printed.err, caplog.text):
        assert KEY not in text
    assert _files_containing(tmp_path, KEY) == [], "the key was written to a file"


def test_an_error_that_quotes_the_key_is_masked(tmp_path, capsys):
    # a key passed where a path is expected ends up in the error message: it is masked there too
    assert main(["ask", "Where is the sofa?", "--memory", str(tmp_path / KEY), "--api-key", KEY]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and KEY not in err and "***" in err


def test_log_records_are_scrubbed(caplog):
    redact.register_secret(KEY)
    logger = logging.getLogger("metamemory.test")
    handler = logging.StreamHandler()
    redact.install_log_filter([handler])
    record = logger.makeRecord("t", logging.INFO, __file__, 1, "calling with key %s", (KEY,), None)
    assert handler.filter(record)
    assert KEY not in record.getMessage() and "***" in record.getMessage()


@pytest.mark.parametrize(
    "argv,expected",
    [
        (["--api-key", KEY, "--out", "x"], ["--api-key", "***", "--out", "x"]),
        ([f"--api-key={KEY}"], ["--api-key=***"]),
        (["--api-k", KEY], ["--api-k", "***"]),
        (["--out", "x"], ["--out", "x"]),
        (["--a", "value"], ["--a", "value"]),  # too short to be taken for the key flag
    ],
)
def test_redact_argv(argv, expected):
    assert redact.redact_argv(argv) == expected


def test_short_values_are_not_secrets():
    redact.register_secret("ab")
    assert redact.scrub("ab cd") == "ab cd"


@pytest.mark.slow
def test_demo_writes_nothing_of_a_key_in_the_environment(tmp_path, monkeypatch):
    from metamemory.demo import run_demo

    monkeypatch.setenv("OPENAI_API_KEY", KEY)
    redact.register_secret(KEY)
    run_demo(tmp_path, size="small", seed=3, per_category=2, embedder_spec="fake:hash-64", progress=False)
    assert _files_containing(tmp_path, KEY) == []


def test_a_usage_error_echoing_the_key_is_masked(capsys):
    # `inspect` takes no --api-key: argparse's "unrecognized arguments" would print it
    with pytest.raises(SystemExit):
        main(["inspect", "--memory", "m", "--api-key", KEY])
    err = capsys.readouterr().err
    assert "unrecognized arguments" in err and KEY not in err


def test_an_error_line_carries_no_terminal_escapes(tmp_path, capsys):
    # a path (or a server's message) with an escape sequence in it is printed inert
    assert main(["ask", "Where is the sofa?", "--memory", str(tmp_path / "m\x1b]0;pwned\x07")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "\x1b" not in err and "\x07" not in err
