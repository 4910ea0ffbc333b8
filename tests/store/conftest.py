"""A real Milvus server for the store tests: milvus-lite's own gRPC server on a loopback TCP port.

The ``milvus_server`` fixture starts it once for the session (``milvus_lite.server.Server`` with
an ``address``: the same binary as a Lite file, but served over TCP, so pymilvus takes its server
code path: ``http://`` URI, no file lock, no process caches) and yields its URI. The tests keep
out of each other's way by collection name (:func:`store_helpers.fresh_name`) or, for whole
memories, by the collection prefix each memory directory records.
"""

from __future__ import annotations

import socket
import time

import pytest

STARTUP_TIMEOUT = 30.0


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _ready(uri: str, deadline: float) -> str | None:
    """None once a client lists the server's collections, else the last failure (at the deadline)."""
    from pymilvus import MilvusClient

    host, port = uri.removeprefix("http://").rsplit(":", 1)
    last = "no answer"
    while time.monotonic() < deadline:
        try:
            socket.create_connection((host, int(port)), timeout=0.5).close()
            client = MilvusClient(uri=uri, timeout=2.0, alias=f"ready-{port}")
            try:
                client.list_collections()
            finally:
                client.close()
            return None
        except Exception as exc:  # not listening yet, or not answering gRPC yet
            last = f"{type(exc).__name__}: {exc}"
            time.sleep(0.05)
    return last


def _stop(server) -> None:
    # With an address, milvus-lite's server does not watch its lock file, so Server.stop() waits
    # 2 s and then kills it; it exits at once on SIGTERM.
    process = getattr(server, "_p", None)
    if process is not None and process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=5)
        except Exception:
            process.kill()
    server.stop()


@pytest.fixture(scope="session")
def milvus_server(tmp_path_factory):
    """The URI ``http://127.0.0.1:PORT`` of a Milvus server (milvus-lite's, on a free loopback
    port, over a temporary db file), started once, always stopped."""
    pytest.importorskip("pymilvus")
    pytest.importorskip("milvus_lite")
    from milvus_lite.server import Server

    from metamemory.store.lite import quiet_lite_logs

    db = tmp_path_factory.mktemp("milvus-server") / "server.db"
    server, uri, failure = None, "", "not started"
    for _ in range(3):  # a free port can be taken between probing it and the server binding it
        uri = f"http://127.0.0.1:{_free_port()}"
        server = Server(str(db), address=uri.removeprefix("http://"))
        with quiet_lite_logs():
            if not server.init():
                failure = f"no milvus binary in {server._bin_path}"
            elif not server.start():
                failure = "its process exited at once"
            else:
                reason = _ready(uri, time.monotonic() + STARTUP_TIMEOUT)
                if reason is None:
                    break
                failure = f"no answer within {STARTUP_TIMEOUT:.0f} s: {reason}"
        _stop(server)
        server = None
    if server is None:
        pytest.fail(f"milvus-lite's server could not be started on 127.0.0.1 ({failure})", pytrace=False)
    try:
        yield uri
    finally:
        _stop(server)
