"""Whole memories on a Milvus server, end to end through the command line: build, inspect and ask
against the loopback server of conftest.py, several memories on one server kept apart by their
collections, and the open checks of memory_dir / memory_meta on a server store."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("pymilvus")
pytest.importorskip("milvus_lite")

from metamemory.cli import main  # noqa: E402
from metamemory.memory_dir import META_FILE, MemoryDir  # noqa: E402
from metamemory.memory_meta import DamagedMemoryError  # noqa: E402


def _captions(path, special: dict[int, str], n: int = 30, x0: float = 0.0):
    entries = [
        {"caption": "a corridor with grey walls", "time": 100.0 + 3 * i, "position": [x0 + 2.0 * i, 0.0, 0.0]}
        for i in range(n)
    ]
    for i, caption in special.items():
        entries[i]["caption"] = caption
    path.write_text(json.dumps(entries))
    return path


@pytest.fixture
def kitchen(tmp_path):
    """The captions file of tests/test_cli.py: a red vending machine at (10, 0)."""
    return _captions(
        tmp_path / "captions.json", {5: "a red vending machine next to a door", 25: "a blue sofa in a lounge"}
    )


def _build(captions, mem, uri, capsys, *extra: str) -> str:
    args = ["-q", "build", str(captions), "--memory", str(mem), "--embedder", "fake:hash-64"]
    assert main([*args, "--store-uri", uri, *extra]) == 0
    return capsys.readouterr().out


def _inspect(mem, capsys) -> dict:
    assert main(["inspect", "--memory", str(mem), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _ask(question: str, mem, capsys) -> dict:
    main(["ask", question, "--memory", str(mem), "--embedder", "fake:hash-64", "--json"])
    return json.loads(capsys.readouterr().out)


def test_build_inspect_and_ask_against_a_server(milvus_server, tmp_path, kitchen, capsys):
    mem = tmp_path / "m"
    assert "30 segments added" in _build(kitchen, mem, milvus_server, capsys)
    meta = json.loads((mem / META_FILE).read_text())
    assert meta["store_uri"] == milvus_server  # kept as given: a server URI passes the inside-check
    assert meta["store_collection"].startswith("memories_m_")
    assert not (mem / "milvus.db").exists()  # nothing of the store in the directory

    summary = _inspect(mem, capsys)
    assert summary["count"] == 30 and summary["store_uri"] == milvus_server
    assert summary["text_search"] == {"available": True, "status": "BM25 (Milvus full-text)"}
    assert summary["extent"]["x_max"] == pytest.approx(58.0)

    answer = _ask("Where is the red vending machine?", mem, capsys)
    assert answer["answer"] == {"x": 10.0, "y": 0.0}
    assert answer["evidence"][0]["caption"].startswith("a red vending machine")

    # a second build of the same recording resumes: everything is already on the server
    assert "0 segments added, 30 already stored" in _build(kitchen, mem, milvus_server, capsys)


def test_memories_on_one_server_keep_apart(milvus_server, tmp_path, kitchen, capsys):
    """Each memory has its own collection: counts, answers and a --rebuild stay within it (all
    memories used to share the collection ``memories``: one memory's inspect counted the other's
    segments, its answers could come from them, and its --rebuild deleted them)."""
    lounge = _captions(tmp_path / "lounge.json", {3: "a green vending machine by a window"}, n=10, x0=500.0)
    a, b = tmp_path / "a", tmp_path / "b"
    _build(kitchen, a, milvus_server, capsys)
    _build(lounge, b, milvus_server, capsys)
    collections = {json.loads((m / META_FILE).read_text())["store_collection"] for m in (a, b)}
    assert len(collections) == 2
    assert (_inspect(a, capsys)["count"], _inspect(b, capsys)["count"]) == (30, 10)
    assert _ask("Where is the vending machine?", b, capsys)["answer"] == {"x": 506.0, "y": 0.0}
    # a never saw b's green machine: "not seen", not an answer from the other collection
    assert _ask("Where is the green vending machine?", a, capsys)["not_seen"] is True

    assert "10 segments added" in _build(lounge, b, milvus_server, capsys, "--rebuild")
    assert (_inspect(a, capsys)["count"], _inspect(b, capsys)["count"]) == (30, 10)
    assert _ask("Where is the red vending machine?", a, capsys)["answer"] == {"x": 10.0, "y": 0.0}


def test_a_server_memory_whose_collection_was_dropped_is_refused(milvus_server, tmp_path, kitchen, capsys):
    from pymilvus import MilvusClient

    mem = tmp_path / "m"
    _build(kitchen, mem, milvus_server, capsys)
    collection = json.loads((mem / META_FILE).read_text())["store_collection"]
    client = MilvusClient(uri=milvus_server)
    try:
        client.drop_collection(collection)
        client.drop_collection(f"{collection}_text")
    finally:
        client.close()
    with pytest.raises(DamagedMemoryError, match="records 30 stored segments but the store"):
        MemoryDir.open(mem).store  # noqa: B018
    assert main(["inspect", "--memory", str(mem)]) == 2
    assert "holds only 0" in capsys.readouterr().err


def test_a_server_memory_from_before_collections_were_recorded_uses_memories(milvus_server, tmp_path):
    """memory.json without store_collection: the collection every server memory used before."""
    from store_helpers import record

    from metamemory.store.milvus import MilvusStore

    root = tmp_path / "old"
    memory = MemoryDir.create(root, "fake:hash-8", 8, store_uri=milvus_server)
    del memory.meta["store_collection"]
    memory.save_meta()
    try:
        with MemoryDir.open(root) as old:
            assert old.store_collection is None and old.store.collection == "memories"
            old.store.add([record(1)])
        with MilvusStore(milvus_server, 8) as default:
            assert default.has(["rec-000001"]) == {"rec-000001"}
    finally:
        from pymilvus import MilvusClient

        client = MilvusClient(uri=milvus_server)  # leave the session's server without it
        try:
            client.drop_collection("memories")
            client.drop_collection("memories_text")
        finally:
            client.close()


def test_a_bad_store_collection_in_memory_json_is_reported(milvus_server, tmp_path):
    root = tmp_path / "m"
    MemoryDir.create(root, "fake:hash-8", 8, store_uri=milvus_server)
    meta = json.loads((root / META_FILE).read_text())
    meta["store_collection"] = 7
    (root / META_FILE).write_text(json.dumps(meta))
    with pytest.raises(DamagedMemoryError, match="store_collection"):
        MemoryDir.open(root)
    meta["store_collection"] = "not a name"
    (root / META_FILE).write_text(json.dumps(meta))
    from metamemory.errors import StoreError

    with pytest.raises(StoreError, match="collection name"):
        MemoryDir.open(root).store  # noqa: B018
