"""What is particular to MilvusStore (the shared contract is in test_contract.py): Lite files,
their caches, the schema before hybrid retrieval, text search on long captions, the fusion checked
against Milvus' own rankers, the vector preload, a TCP server, opening and damage errors.

Tests whose behaviour must be the same on a Lite file and on a Milvus server run on both (the
``backend`` parameter: ``lite`` or ``server``, the loopback server of conftest.py); those about
the file itself (its lock, another process, damage, a killed process, the process caches) are
Lite-only. Milvus Lite starts a server subprocess per file (~1 s), so most tests share one file
(or the one server) and get a fresh collection each; tests about opening, closing and reopening
a Lite file use their own file.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest

pytest.importorskip("pymilvus")
pytest.importorskip("milvus_lite")

from store_helpers import (  # noqa: E402
    BACKENDS,
    DIM,
    assert_same,
    fresh_name,
    old_schema_collection,
    record,
    unit,
)

from metamemory.errors import MemoryMismatchError, StoreError  # noqa: E402
from metamemory.store import MemoryStore, open_store, text_search_status  # noqa: E402
from metamemory.store.milvus import MilvusStore  # noqa: E402
from metamemory.store.rows import MAX_CAPTION_BYTES  # noqa: E402


@pytest.fixture(scope="module")
def shared_db(tmp_path_factory):
    """One Lite file for the module, kept open so its server runs once."""
    path = tmp_path_factory.mktemp("milvus") / "shared.db"
    keeper = MilvusStore(str(path), DIM, collection="keeper")
    yield path
    keeper.close()


@pytest.fixture(params=BACKENDS)
def uri(request):
    """Where a test's Milvus lives: the module's Lite file, or the loopback Milvus server."""
    if request.param == "server":
        return request.getfixturevalue("milvus_server")
    return str(request.getfixturevalue("shared_db"))


@pytest.fixture(params=["cache", "nocache", "server"])
def store(request):
    """A fresh, empty collection: in the Lite file with the position cache and without it, and on
    the Milvus server (no caches)."""
    if request.param == "server":
        s = MilvusStore(request.getfixturevalue("milvus_server"), DIM, collection=fresh_name("t"))
    else:
        shared_db = request.getfixturevalue("shared_db")
        s = MilvusStore(str(shared_db), DIM, collection=fresh_name("t"), cache=request.param == "cache")
    yield s
    s.close()


@pytest.fixture
def cached(shared_db):
    """A fresh collection in the Lite file, with its process caches (Lite-only tests)."""
    s = MilvusStore(str(shared_db), DIM, collection=fresh_name("t"))
    yield s
    s.close()


@pytest.fixture
def either(uri):
    """A fresh collection with the store's defaults, in the Lite file (caches on) or on the server."""
    s = MilvusStore(uri, DIM, collection=fresh_name("t"))
    yield s
    s.close()


# ---- writing and reading -------------------------------------------------------------------


def test_is_a_memory_store_and_open_store_picks_it(tmp_path):
    with open_store(str(tmp_path / "m.db"), DIM) as s:
        assert isinstance(s, MilvusStore)
        assert isinstance(s, MemoryStore)
        assert s.uri == str((tmp_path / "m.db").resolve())
        assert s.collection == "memories"
        assert s.count() == 0
        assert s.supports_text and text_search_status(s) == "BM25 (Milvus full-text)"


def test_open_store_on_a_server_takes_the_uri_as_given_and_a_collection(milvus_server):
    name = fresh_name("named")
    with open_store(milvus_server, DIM, collection=name) as s:
        assert isinstance(s, MilvusStore)
        assert (s.uri, s.collection, s._conn.text_collection) == (milvus_server, name, f"{name}_text")
        assert s.count() == 0 and s.supports_text
        assert {name, f"{name}_text"} <= set(s._conn.client.list_collections())
    for bad in ("has-dash", "1digit", "a b", "", "x" * 251):
        with pytest.raises(StoreError, match="collection name"):
            open_store(milvus_server, DIM, collection=bad)


def test_records_milvus_cannot_hold_are_refused(store):
    with pytest.raises(StoreError, match="quote"):
        store.add([record(1, id="it's")])
    with pytest.raises(StoreError, match="image_path"):
        store.add([record(1, image_path="x" * 2000)])
    with pytest.raises(StoreError, match="128 bytes"):
        store.add([record(1, id="x" * 200)])
    assert store.count() == 0


def test_long_captions_are_truncated_at_a_character_boundary(either):
    euro = "€" * 30_000  # 90 000 bytes; 65535 is not a multiple of 3
    with pytest.warns(UserWarning, match="truncated"):
        either.add([record(1, caption=euro), record(2, caption="a" * 70_000)])
    one, two = either.get(["rec-000001", "rec-000002"])
    assert one.caption == "€" * (MAX_CAPTION_BYTES // 3)
    assert two.caption == "a" * MAX_CAPTION_BYTES
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        either.add([record(3, caption="é" * (MAX_CAPTION_BYTES // 2))])  # 65534 bytes: kept whole
    assert either.get(["rec-000003"])[0].caption == "é" * (MAX_CAPTION_BYTES // 2)


def test_two_stores_on_one_collection_see_each_others_writes(uri):
    """In one process on a Lite file (they share its cache), or as two clients of a server."""
    name = fresh_name("t")
    a = MilvusStore(uri, DIM, collection=name)
    b = MilvusStore(uri, DIM, collection=name)
    try:
        a.add([record(1, x=1.0)])
        assert a.positions()[0] == ["rec-000001"]
        b.add([record(2, x=2.0)])
        b.delete(["rec-000001"])
        assert a.positions()[0] == ["rec-000002"]
        assert [r.id for r in a.within(2.0, 0.0, 0.1)] == ["rec-000002"]
        b.close()
        assert a.count() == 1  # closing one store leaves the other working
    finally:
        b.close()
        a.close()
    with pytest.raises(StoreError, match="closed"):
        a.count()


# ---- text search, hybrid fusion, vector preload --------------------------------------------

WORDS = (  # noqa: SIM905 (a word list is easier to read as one string)
    "hallway doorway pane staircase lift foyer placard fern seat desk bench signpost pointer way out "
    "hydrant cupboard locker copier booth counter rack rug tiles roof light mirror brick concrete "
    "crimson navy olive amber ivory slate oak steel big tiny ajar shut east west close distant"
).split()


def gpt_like(rng: np.random.Generator, words: int) -> str:
    """A long caption in the manner of a real GPT caption (several KB): sentences of common words."""
    out = []
    while sum(len(s) for s in out) < words * 6:
        n = int(rng.integers(8, 20))
        out.append("The image shows a " + " ".join(rng.choice(WORDS, n)) + ".")
    return " ".join(out)


def test_long_captions_are_analysed_whole_and_score_as_in_memory(either):
    from metamemory.store.in_memory import InMemoryStore

    rng = np.random.default_rng(4)
    captions = [gpt_like(rng, int(rng.integers(300, 1500))) for _ in range(40)]  # ~2-9 KB each
    captions[5] = gpt_like(rng, 9000)[: MAX_CAPTION_BYTES - 40] + " a zeppelin hangar"  # ~65 KB
    captions[6] = "POLICE " + gpt_like(rng, 400)
    captions[7] = "police police " + gpt_like(rng, 40)
    assert max(len(c.encode()) for c in captions) <= MAX_CAPTION_BYTES
    assert sorted(len(c) for c in captions)[20] > 3000
    recs = [record(i, caption=c) for i, c in enumerate(captions)]
    either.add(recs)
    memory = InMemoryStore(DIM)
    memory.add(recs)
    (hit,) = either.search_text("zeppelin", 5)  # its last words, 65 KB in
    assert hit.record.id == "rec-000005" and hit.record.caption == captions[5]
    assert [h.record.id for h in either.search_text("police", 5)] == ["rec-000007", "rec-000006"]
    for query in ("yellow bench near the exit", "a metal locker", "zeppelin", "grey tiles on the wall"):
        milvus = [(h.record.id, h.score) for h in either.search_text(query, 10)]
        mine = [(h.record.id, h.score) for h in memory.search_text(query, 10)]
        assert [i for i, _ in milvus] == [i for i, _ in mine], query
        np.testing.assert_allclose([s for _, s in milvus], [s for _, s in mine], rtol=1e-4)


def _one_collection(client, name: str, recs) -> None:
    """Dense and BM25 fields in one collection, as Milvus' own hybrid_search needs them."""
    import pymilvus

    from metamemory.store.schema import create_one_collection

    create_one_collection(client, pymilvus, name, DIM)
    client.upsert(name, [{"id": r.id, "embedding": r.embedding, "caption": r.caption} for r in recs])


def _legs(client, name: str, query, text: str, depth: int):
    dense = client.search(
        name, [query], limit=depth, anns_field="embedding", search_params={"metric_type": "IP"}
    )
    lexical = client.search(
        name, [text], limit=depth, anns_field="sparse", search_params={"metric_type": "BM25"}
    )
    return [(h["id"], h["distance"]) for h in dense[0]], [(h["id"], h["distance"]) for h in lexical[0]]


def test_rrf_fusion_is_milvus_rrf_ranker(either):
    """Our in-process RRF gives the scores Milvus' own hybrid_search with RRFRanker(60) gives (on
    one collection holding both fields), and the store, with its text in a collection of its own,
    gives the same fused scores."""
    from pymilvus import AnnSearchRequest, RRFRanker

    from metamemory.store.fusion import candidates, fuse

    recs, query = _haystack(200, seed=9)
    either.add(recs)
    client, name = either._conn.client, fresh_name("one")
    _one_collection(client, name, recs)
    for text in ("yellow police call pole", "police stairs", "emergency box by the stairs"):  # no ties
        depth = candidates(10)
        reqs = [
            AnnSearchRequest([query], "embedding", {"metric_type": "IP"}, depth),
            AnnSearchRequest([text], "sparse", {"metric_type": "BM25"}, depth),
        ]
        theirs = {
            h["id"]: h["distance"] for h in client.hybrid_search(name, reqs, RRFRanker(60), limit=10)[0]
        }
        ours = {f.id: f.score for f in fuse(*_legs(client, name, query, text, depth), 10)}
        kth = min(ours.values())
        assert {i for i, s in ours.items() if s > kth + 1e-9} <= set(theirs), text  # ties at the cut aside
        for i in set(ours) & set(theirs):
            assert ours[i] == pytest.approx(theirs[i], abs=1e-6)
        got = {h.record.id: h.score for h in either.hybrid_search(query, text, 10)}
        assert got == pytest.approx(ours)


def test_why_weighted_fusion_is_not_left_to_milvus_lite(either):
    """Milvus Lite 2.5.1's WeightedRanker normalises the IP term as we do, but a BM25 score as if
    it were a distance (1 - 2 atan(s) / pi): the better the text match, the lower its share. If this
    fails, Milvus Lite changed: the in-process fusion could go back to the library."""
    import math

    from pymilvus import AnnSearchRequest, WeightedRanker

    recs, query = _haystack(60, seed=3)
    client, name = either._conn.client, fresh_name("one")
    _one_collection(client, name, recs)
    text = "yellow police call pole"
    dense, lexical = (dict(leg) for leg in _legs(client, name, query, text, 60))
    reqs = [
        AnnSearchRequest([query], "embedding", {"metric_type": "IP"}, 60),
        AnnSearchRequest([text], "sparse", {"metric_type": "BM25"}, 60),
    ]
    hits = client.hybrid_search(name, reqs, WeightedRanker(0.5, 0.5), limit=60)[0]
    for h in hits:
        d = 0.5 * (0.5 + math.atan(dense[h["id"]]) / math.pi)
        lx = lexical.get(h["id"])
        expected = d + (0.5 * (1 - 2 * math.atan(lx) / math.pi) if lx is not None else 0.0)
        assert h["distance"] == pytest.approx(expected, abs=1e-5)
    assert lexical  # the police box matched


def _haystack(n: int, seed: int):
    rng = np.random.default_rng(seed)
    query = unit(rng.normal(size=DIM))
    recs = []
    for i in range(n):
        caption = f"a grey corridor with white walls and door {i}"
        if i % 23 == 5:  # each a different length, so that no two BM25 scores tie
            caption = "a bright yellow emergency call box labeled POLICE HELP" + " by the stairs" * (i // 23)
        recs.append(record(i, x=float(i % 40), emb=unit(rng.normal(size=DIM)), caption=caption))
    return recs, query


def test_dense_leg_from_the_vector_cache_gives_milvus_results(shared_db):
    from metamemory.store.base import Filter

    name = fresh_name("t")
    plain = MilvusStore(str(shared_db), DIM, collection=name, vector_cache=False)
    cached = MilvusStore(str(shared_db), DIM, collection=name)
    try:
        recs, query = _haystack(300, seed=12)
        plain.add(recs)
        assert plain.load_vectors() is False  # off
        assert cached.load_vectors(timeout=60) is True
        cached.add([record(1000, x=3.0, emb=query, caption="a yellow police box")])  # after loading
        cached.delete(["rec-000005"])
        rng = np.random.default_rng(2)
        for text, flt in [
            ("yellow police", None),
            ("door 7", Filter(x_max=20.0)),
            ("white", Filter(time_min=50.0)),
        ]:
            q = unit(query + 0.5 * rng.normal(size=DIM))
            for fusion in ("rrf", "weighted"):
                a = plain.hybrid_search(q, text, 8, flt, fusion=fusion)
                b = cached.hybrid_search(q, text, 8, flt, fusion=fusion)
                assert [h.record.id for h in a] == [h.record.id for h in b], (text, fusion)
                np.testing.assert_allclose([h.score for h in a], [h.score for h in b], rtol=1e-5)
                np.testing.assert_allclose([h.dense for h in a], [h.dense for h in b], atol=1e-6)
                for x, y in zip(a, b, strict=True):  # records from the process cache, as stored
                    assert_same(x.record, y.record)
        assert "rec-001000" in {h.record.id for h in cached.hybrid_search(query, "police", 3)}
        assert "rec-000005" not in {h.record.id for h in cached.hybrid_search(query, "police", 50)}
    finally:
        cached.close()
        plain.close()


def test_a_memory_too_big_for_the_vector_cache_stays_on_milvus(cached, monkeypatch):
    import metamemory.store.milvus as milvus

    recs, query = _haystack(100, seed=4)
    cached.add(recs)
    monkeypatch.setattr(milvus, "VECTOR_CACHE_MAX_BYTES", 99 * DIM * 4)
    assert cached.load_vectors() is False
    hits = cached.hybrid_search(query, "yellow police call pole", 5)
    assert any(h.lexical for h in hits) and all(h.dense is not None for h in hits)


def test_a_memory_built_before_hybrid_retrieval(tmp_path, capsys):
    """A memory directory whose Milvus file has the old schema opens, searches, takes new records
    and says in `metamemory inspect` that text search needs a rebuild."""
    import json

    from metamemory.cli import main
    from metamemory.memory import Memory

    root = tmp_path / "old-mem"
    memory = Memory.create(root, "fake:hash-8", DIM)
    old_schema_collection(memory.store_uri, "memories", DIM)
    recs, query = _haystack(50, seed=1)
    with memory:
        store = memory.store
        assert store.supports_text is False
        store.add(recs)
        assert [h.record.id for h in store.hybrid_search(query, "police", 3)] == [
            h.record.id for h in store.search(query, 3)
        ]
        with pytest.raises(StoreError, match="build the recording again"):
            store.search_text("police", 3)
        assert text_search_status(store).startswith("unavailable")
    assert main(["inspect", "--memory", str(root)]) == 0
    out = capsys.readouterr().out
    assert "text search unavailable (memory built before hybrid retrieval; rebuild it to enable)" in out
    assert main(["inspect", "--memory", str(root), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["count"] == 50 and summary["text_search"]["available"] is False
    new = tmp_path / "new-mem"
    with Memory.create(new, "fake:hash-8", DIM) as m:
        m.store.add(recs)
    assert main(["inspect", "--memory", str(new), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["text_search"] == {
        "available": True,
        "status": "BM25 (Milvus full-text)",
    }


def test_text_and_hybrid_search_on_a_milvus_server(milvus_server):
    """The server code path (no caches), against milvus-lite's own gRPC server on a TCP port."""
    with MilvusStore(milvus_server, DIM, collection=fresh_name("t"), connect_timeout=30) as s:
        assert not s._conn.lite and s._conn.path is None
        assert s.supports_text and not s.load_vectors()
        recs, query = _haystack(80, seed=5)
        s.add(recs)
        assert s.search_text("police", 3)[0].record.caption.endswith("POLICE HELP")
        hits = s.hybrid_search(query, "yellow police call pole", 5)
        assert any(h.lexical for h in hits) and all(h.dense is not None for h in hits)
        assert len(s.captions()[0]) == 80
        assert not s._shared.positions and not s._shared.vectors  # nothing cached for a server


@pytest.mark.parametrize("scheme", ["tcp", "grpc", "HTTP"])
def test_a_server_is_reached_by_every_server_scheme(milvus_server, scheme):
    uri = f"{scheme}://{milvus_server.removeprefix('http://')}"
    with MilvusStore(uri, DIM, collection=fresh_name("scheme")) as s:
        assert s.uri == uri and not s._conn.lite
        s.add([record(1)])
        assert s.count() == 1


# ---- opening, persistence and errors -------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
def test_persists_after_close_and_reopen(tmp_path, request, backend):
    if backend == "server":  # a collection of its own on the one server, reopened by new clients
        path, name = request.getfixturevalue("milvus_server"), fresh_name("reopen")
    else:
        path, name = str(tmp_path / "mem.db"), "memories"
    recs = [record(i, x=float(i), y=2.0 * i) for i in range(20)]
    with MilvusStore(path, DIM, name) as s:
        s.add(recs)
    with MilvusStore(path, DIM, name) as s:
        assert s.count() == 20
        assert_same(recs[7], s.get(["rec-000007"])[0])
        assert [r.id for r in s.within(3.0, 6.0, 0.1)] == ["rec-000003"]
    with pytest.raises(MemoryMismatchError, match="8-d"):
        MilvusStore(path, 16, name)
    with MilvusStore(path, DIM, name) as s:  # a failed open released the file
        assert s.count() == 20


def test_bad_paths(tmp_path):
    with pytest.raises(StoreError, match=r"\.db"):
        MilvusStore(str(tmp_path / "memory.sqlite"), DIM)
    with pytest.raises(StoreError, match="36"):
        MilvusStore(str(tmp_path / "a file name.db"), DIM)
    (tmp_path / "dir.db").mkdir()
    with pytest.raises(StoreError, match="not a Milvus Lite file"):
        MilvusStore(str(tmp_path / "dir.db"), DIM)


def test_a_garbage_file_is_reported_damaged(tmp_path):
    path = tmp_path / "milvus.db"
    path.write_bytes(b"this is not a database" * 100)
    with pytest.raises(StoreError, match="damaged") as err:
        MilvusStore(str(path), DIM)
    assert str(path.resolve()) in str(err.value)


def test_a_partly_overwritten_file_is_reported_damaged(tmp_path):
    # Milvus Lite itself opens such a file and silently loads fewer rows.
    path = tmp_path / "milvus.db"
    with MilvusStore(str(path), 64) as s:
        rng = np.random.default_rng(0)
        s.add([record(i, emb=unit(rng.normal(size=64))) for i in range(3000)])
    size = path.stat().st_size
    with open(path, "r+b") as fh:
        fh.seek(size // 3)
        fh.write(np.random.default_rng(1).bytes(32_768))
    with pytest.raises(StoreError, match="damaged"):
        MilvusStore(str(path), 64)


def _child(code: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONWARNINGS="error")
    return subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(code)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def test_a_file_open_in_another_process_is_refused(tmp_path):
    path = str(tmp_path / "milvus.db")
    child = _child(
        f"""
        from metamemory.store.milvus import MilvusStore
        s = MilvusStore({path!r}, {DIM})
        print("ready", flush=True)
        input()
        s.close()
        """
    )
    try:
        assert child.stdout.readline().strip() == "ready", child.stderr.read()
        with pytest.raises(StoreError, match="another process") as refused:
            MilvusStore(path, DIM)
        # it says what to do today, and names no command that does not exist
        assert "--store-uri" in str(refused.value) and "metamemory serve" not in str(refused.value)
    finally:
        child.communicate("\n", timeout=30)
    assert child.returncode == 0  # also: no warning at import (PYTHONWARNINGS=error)
    with MilvusStore(path, DIM) as s:  # free again once the other process closed it
        assert s.count() == 0


def test_added_records_survive_a_killed_process(tmp_path):
    path = str(tmp_path / "milvus.db")
    child = _child(
        f"""
        import os, signal
        import numpy as np
        from metamemory.store.milvus import MilvusStore
        from metamemory.types import MemoryRecord
        s = MilvusStore({path!r}, {DIM})
        v = np.ones({DIM}, np.float32) / np.sqrt({DIM})
        s.add([MemoryRecord(f"r-{{i}}", "c", v, float(i), 0.0, 1.0, float(i), 0.0) for i in range(50)])
        os.kill(os.getpid(), signal.SIGKILL)  # no close(), no flush
        """
    )
    _, err = child.communicate(timeout=60)
    assert child.returncode == -9, err
    with MilvusStore(path, DIM) as s:
        assert s.count() == 50
        assert len(s.within(0.0, 0.0, 100.0)) == 50


def test_unreachable_server_names_the_uri():
    with pytest.raises(StoreError, match=r"http://127\.0\.0\.1:9"):
        MilvusStore("http://127.0.0.1:9", DIM, connect_timeout=0.5)


def test_missing_pymilvus_says_what_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "pymilvus", None)
    with pytest.raises(StoreError, match=r"pip install 'metamemory\[milvus\]'"):
        MilvusStore(str(tmp_path / "m.db"), DIM)


def test_text_index_false_creates_the_schema_from_before_hybrid_retrieval(uri):
    """The benchmarks' reference: a dense-only collection exactly like the frozen old schema."""
    plain = MilvusStore(uri, DIM, collection=fresh_name("t"), text_index=False)
    old_name = fresh_name("old")
    old_schema_collection(uri, old_name, DIM)
    old = MilvusStore(uri, DIM, collection=old_name)
    try:

        def fields(store):
            info = store._conn.client.describe_collection(store.collection)
            return [(f["name"], f["type"], f.get("params")) for f in info["fields"]]

        assert not plain.supports_text and not old.supports_text
        assert fields(plain) == fields(old)
        with_text = MilvusStore(uri, DIM, collection=fresh_name("t"))
        try:  # the text lives beside the main collection, whose schema is the one from before
            assert with_text.supports_text and fields(with_text) == fields(old)
        finally:
            with_text.close()
    finally:
        old.close()
        plain.close()



def test_get_is_served_from_the_loaded_record_cache(shared_db, monkeypatch):
    # once the cache of whole records is loaded, get() needs no Milvus round trip (SRR's within()
    # gets hundreds of records per call) and still sees the writes made after the load
    name = fresh_name("t")
    plain = MilvusStore(str(shared_db), DIM, collection=name, vector_cache=False)
    cached = MilvusStore(str(shared_db), DIM, collection=name)
    try:
        recs, _ = _haystack(50, seed=3)
        plain.add(recs)
        assert cached.load_vectors(timeout=60) is True
        cached.add([record(900, x=7.0, caption="added after the load")])
        cached.delete(["rec-000004"])
        ids = ["rec-000900", "rec-000002", "nope", "rec-000004", "rec-000002"]
        expected = plain.get(ids)
        assert [r.id for r in expected] == ["rec-000900", "rec-000002", "rec-000002"]

        def no_milvus(*a, **k):
            raise AssertionError("get() went to Milvus although the cache is loaded")

        monkeypatch.setattr(cached._conn, "search", no_milvus)
        got = cached.get(ids)
        assert [r.id for r in got] == [r.id for r in expected]
        for a, b in zip(got, expected, strict=True):
            assert_same(a, b)
    finally:
        cached.close()
        plain.close()
