"""``metamemory serve`` refuses unsafe command lines before opening anything; ``ask --server``
refuses local-only flags and reports an unreachable server in one line."""

from __future__ import annotations

import json
import socket

import pytest
from serve_helpers import TOKEN

import metamemory.cli.serve as serve_cli
from metamemory.cli import main
from metamemory.errors import MetamemoryError
from metamemory.serve.security import check_bind, is_loopback, read_token_file


@pytest.fixture
def nothing_starts(monkeypatch):
    """Fail the test, rather than hang it, if serve gets as far as listening or opening the memory."""

    def must_not(*args, **kwargs):
        raise AssertionError("serve went on to listen: the safety check did not refuse")

    monkeypatch.setattr(serve_cli, "_listen", must_not)


@pytest.mark.parametrize("host", ["0.0.0.0", "::", "192.168.1.20", "robot-pc.local"])
def test_serve_refuses_a_non_loopback_host_without_a_token(tmp_path, capsys, nothing_starts, host):
    assert main(["serve", "--memory", str(tmp_path / "mem"), "--host", host]) == 2
    err = capsys.readouterr().err
    assert f"refusing to serve on {host}" in err and "--token-file" in err and "--insecure" in err


@pytest.mark.parametrize("host", ["127.0.0.1", "127.0.0.5", "::1", "[::1]", "localhost"])
def test_loopback_hosts_need_no_token(host):
    assert is_loopback(host)
    check_bind(host, None, False)


def test_a_token_or_insecure_lets_a_public_host_past_the_check(tmp_path, capsys, caplog, monkeypatch):
    def listened(host, port):
        raise MetamemoryError(f"reached listen on {host}")

    monkeypatch.setattr(serve_cli, "_listen", listened)
    token = tmp_path / "token"
    token.write_text(TOKEN + "\n")
    token.chmod(0o600)
    mem = str(tmp_path / "mem")
    assert main(["serve", "--memory", mem, "--host", "0.0.0.0", "--token-file", str(token)]) == 2
    assert "reached listen on 0.0.0.0" in capsys.readouterr().err
    assert main(["serve", "--memory", mem, "--host", "0.0.0.0", "--insecure"]) == 2
    assert "reached listen on 0.0.0.0" in capsys.readouterr().err
    assert "WITHOUT a token" in caplog.text


def test_bad_token_files_are_refused_with_how_to_make_one(tmp_path, capsys, nothing_starts):
    short = tmp_path / "short"
    short.write_text("abc")
    for path, says in ((tmp_path / "missing", "does not exist"), (short, "at least 16")):
        assert main(["serve", "--memory", str(tmp_path), "--token-file", str(path)]) == 2
        err = capsys.readouterr().err
        assert says in err and "secrets.token_urlsafe" in err
    with pytest.raises(MetamemoryError, match="without spaces"):
        spaced = tmp_path / "spaced"
        spaced.write_text("two words in a token file")
        read_token_file(spaced)


def test_a_busy_port_is_one_clear_error():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(MetamemoryError, match="choose another --port"):
            serve_cli._listen("127.0.0.1", port)


def test_serve_help_teaches(capsys):
    with pytest.raises(SystemExit):
        main(["serve", "--help"])
    out = capsys.readouterr().out
    for words in (
        "--token-file",
        "--insecure",
        "--cors-origin",
        "--workers",
        "--llm",
        "--embedder",
        "curl",
        "/v1/ask",
    ):
        assert words in out, words


def test_ask_needs_a_memory_or_a_server(capsys):
    assert main(["ask", "Where is the gym?"]) == 2
    err = capsys.readouterr().err
    assert "--memory DIR" in err and "--server URL" in err


@pytest.mark.parametrize(
    "flags", [["--llm", "openai:gpt-4o"], ["--memory", "mem"], ["--planner", "rules"], ["--map", "m.png"]]
)
def test_ask_server_refuses_flags_the_server_decides(capsys, flags):
    assert main(["ask", "Where is the gym?", "--server", "http://127.0.0.1:9", *flags]) == 2
    assert "cannot be used with --server" in capsys.readouterr().err


def test_ask_server_that_is_down_is_one_line_or_an_answer_shaped_json(capsys):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        url = f"http://127.0.0.1:{s.getsockname()[1]}"
    assert main(["ask", "Where is the gym?", "--server", url]) == 2
    assert "cannot reach a metamemory server" in capsys.readouterr().err
    assert main(["ask", "Where is the gym?", "--server", url, "--json"]) == 2
    out = json.loads(capsys.readouterr().out)
    assert out["answer"] is None and "cannot reach" in out["reason"]
    assert main(["ask", "Where is the gym?", "--server", "ftp://x"]) == 2


def test_connect_gives_a_remote_memory_that_hides_its_token(monkeypatch):
    from metamemory.serve.client import RemoteMemory, connect

    remote = connect("http://127.0.0.1:8765/", token=TOKEN)
    assert isinstance(remote, RemoteMemory) and remote.url == "http://127.0.0.1:8765"
    assert TOKEN not in repr(remote)
    monkeypatch.setenv("METAMEMORY_TOKEN", TOKEN)
    assert connect("http://127.0.0.1:8765")._token == TOKEN


def test_a_remote_answer_prints_as_a_local_one(hand_memory):
    from metamemory.cli.ask import format_answer
    from metamemory.serve.client import answer_view

    for question, at in (
        ("Where is the red vending machine?", (0.0, 0.0)),
        ("Where is the unicorn stable?", None),
    ):
        answer = hand_memory.ask(question, at=at)
        wire = json.loads(json.dumps(answer.to_json(), default=float))
        assert format_answer(answer_view(wire)) == format_answer(answer)
