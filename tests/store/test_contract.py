"""The MemoryStore contract, run against every implementation: Milvus Lite with its position cache,
Milvus Lite without it, a real Milvus server (milvus-lite's gRPC server on a loopback port, see
conftest.py: the server code path end to end) and the in-memory store.

Milvus Lite starts a server subprocess per file (~1 s), so the Lite variants share one file, the
server variant one server, and each test gets a fresh collection.
"""

from __future__ import annotations

import numpy as np
import pytest
from store_helpers import DIM, assert_same, fresh_name, old_schema_collection, record, unit

from metamemory.errors import StoreError
from metamemory.store import Filter, MemoryStore, open_store
from metamemory.store.in_memory import InMemoryStore
from metamemory.types import MemoryRecord

KINDS = ["milvus-cache", "milvus-nocache", "milvus-server", "memory"]


@pytest.fixture(scope="module")
def shared_db(tmp_path_factory):
    """One Lite file for the module, kept open so its server runs once."""
    pytest.importorskip("pymilvus")
    pytest.importorskip("milvus_lite")
    from metamemory.store.milvus import MilvusStore

    path = tmp_path_factory.mktemp("milvus") / "contract.db"
    keeper = MilvusStore(str(path), DIM, collection="keeper")
    yield path
    keeper.close()


def make_store(kind: str, request) -> MemoryStore:
    if kind == "memory":
        return InMemoryStore(DIM)
    from metamemory.store.milvus import MilvusStore

    if kind == "milvus-server":
        return MilvusStore(request.getfixturevalue("milvus_server"), DIM, collection=fresh_name("c"))
    db = request.getfixturevalue("shared_db")
    return MilvusStore(str(db), DIM, collection=fresh_name("c"), cache=kind == "milvus-cache")


@pytest.fixture(params=KINDS)
def store(request):
    s = make_store(request.param, request)
    yield s
    s.close()


@pytest.fixture(params=["milvus", "milvus-server", "memory"])
def old_store(request):
    """A store without a text index: a Milvus collection (in a Lite file or on the server) of the
    schema before hybrid retrieval, or an in-memory store made without one."""
    if request.param == "memory":
        s = InMemoryStore(DIM, supports_text=False)
    else:
        from metamemory.store.milvus import MilvusStore

        if request.param == "milvus-server":
            uri = request.getfixturevalue("milvus_server")
        else:
            uri = str(request.getfixturevalue("shared_db"))
        name = fresh_name("old")
        old_schema_collection(uri, name, DIM)
        s = MilvusStore(uri, DIM, collection=name)
    yield s
    s.close()


# ---- writing and reading -------------------------------------------------------------------


def test_is_a_memory_store(store):
    assert isinstance(store, MemoryStore)
    assert store.count() == 0
    assert store.supports_text


def test_open_store_memory_uri_gives_a_fresh_in_memory_store():
    a, b = open_store("memory://", DIM), open_store("memory://", DIM)
    assert isinstance(a, InMemoryStore) and a.dimension == DIM
    a.add([record(1)])
    assert (a.count(), b.count()) == (1, 0)
    a.close()
    with pytest.raises(StoreError, match="closed"):
        a.count()


def test_round_trip_of_every_field(store):
    rec = MemoryRecord(
        id="walk 1/ü-000042",
        caption="A red vending machine — next to the library's entrance.\nSecond line: ☕",
        embedding=unit(np.arange(1, DIM + 1) * np.pi),
        time=1_700_000_123.456789,
        start_time=1_700_000_121.9,
        end_time=1_700_000_124.999999,
        x=-12.345678901234567,
        y=0.1 + 0.2,
        z=1e-300,
        yaw=-3.141592653589793,
        image_path="images/walk 1-000042.jpg",
        recording_id="walk 1/ü",
        segment_index=42,
    )
    store.add([rec])
    (got,) = store.get([rec.id])
    assert_same(rec, got)
    (hit,) = store.search(rec.embedding, 1)
    assert_same(rec, hit.record)
    assert store.within(rec.x, rec.y, 0.0)[0].id == rec.id
    got.embedding[0] = 99.0  # what get() hands out is the caller's
    assert store.get([rec.id])[0].embedding[0] != 99.0


def test_upsert_replaces_and_never_duplicates(store):
    store.add([record(1, caption="old"), record(2)])
    store.add([record(1, caption="new", x=5.0), record(1, caption="newest", x=7.0)])
    assert store.count() == 2
    (got,) = store.get(["rec-000001"])
    assert (got.caption, got.x) == ("newest", 7.0)
    ids, xyz, _ = store.positions()
    assert sorted(ids) == ["rec-000001", "rec-000002"]
    assert xyz[ids.index("rec-000001"), 0] == 7.0
    assert [r.id for r in store.within(7.0, 0.0, 0.5)] == ["rec-000001"]
    assert [h.record.id for h in store.search_text("newest", 5)] == ["rec-000001"]
    assert store.search_text("old", 5) == []


def test_get_keeps_the_order_asked_and_skips_unknown(store):
    store.add([record(i) for i in range(300)])  # more than one Milvus query batch
    asked = [f"rec-{i:06d}" for i in (299, 5, 17, 0, 260)] + ["nope", "rec-000005"]
    assert [r.id for r in store.get(asked)] == asked[:5] + ["rec-000005"]
    order = [f"rec-{i:06d}" for i in np.random.default_rng(1).permutation(300)]
    assert [r.id for r in store.get(order)] == order
    assert store.get([]) == []


def test_has_and_count(store):
    assert store.has(["rec-000001"]) == set()
    store.add([record(i) for i in range(0, 2500, 2)])  # 1250 records, has() spans two batches
    assert store.count() == 1250
    asked = [f"rec-{i:06d}" for i in range(2500)]
    assert store.has(asked) == set(asked[::2])
    store.positions()  # loads the cache in cached mode: answers must not change
    assert store.has(asked) == set(asked[::2])
    assert store.count() == 1250


def test_bad_records_are_refused(store):
    with pytest.raises(StoreError, match="4"):
        store.add([record(1, emb=np.ones(4, np.float32))])
    with pytest.raises(StoreError, match="NaN"):
        store.add([record(1, emb=np.full(DIM, np.nan, np.float32))])
    with pytest.raises(StoreError, match="time"):
        store.add([record(1, t=float("inf"))])
    with pytest.raises(StoreError, match="non-empty"):
        store.add([record(1, id="")])
    assert store.count() == 0


def test_delete(store):
    store.add([record(i, x=float(i), caption=f"memory {i} with a unique word{i}") for i in range(10)])
    store.positions()
    store.delete(["rec-000003", "rec-000004", "unknown"])
    assert store.count() == 8
    assert store.has(["rec-000003", "rec-000005"]) == {"rec-000005"}
    assert store.get(["rec-000003"]) == []
    assert "rec-000004" not in store.positions()[0]
    assert [r.id for r in store.within(3.5, 0.0, 1.5)] == ["rec-000002", "rec-000005"]
    hits = store.search(store.get(["rec-000005"])[0].embedding, 10)
    assert {h.record.id for h in hits} == {f"rec-{i:06d}" for i in (0, 1, 2, 5, 6, 7, 8, 9)}
    assert store.search_text("word3", 5) == []
    assert "rec-000003" not in store.captions()[0]


# ---- dense search --------------------------------------------------------------------------


def test_search_ranks_by_inner_product(store):
    query = unit(np.eye(DIM)[0])
    angles = [0.0, 0.3, 0.6, 0.9, 1.2, 1.5, 2.0, 3.0]
    recs = []
    for i, a in enumerate(angles):
        v = np.zeros(DIM, np.float32)
        v[0], v[1] = np.cos(a), np.sin(a)
        recs.append(record(i, emb=v))
    store.add(recs[::-1])
    hits = store.search(query, 3)
    assert [h.record.id for h in hits] == ["rec-000000", "rec-000001", "rec-000002"]
    np.testing.assert_allclose([h.score for h in hits], np.cos(angles[:3]), atol=1e-6)
    everything = store.search(-query, 100)
    assert [h.record.id for h in everything] == [f"rec-{i:06d}" for i in range(len(angles))][::-1]
    assert store.search(query, 0) == []
    with pytest.raises(StoreError, match="8-d"):
        store.search(np.ones(3), 3)


def test_search_with_many_results(store):
    rng = np.random.default_rng(7)
    vecs = rng.normal(size=(400, DIM)).astype(np.float32)
    vecs /= np.linalg.norm(vecs, axis=1, keepdims=True)
    store.add([record(i, emb=vecs[i]) for i in range(400)])
    query = unit(rng.normal(size=DIM))
    hits = store.search(query, 300)  # Milvus fetches these in batches
    expected = np.argsort(-(vecs @ query), kind="stable")[:300]
    assert [h.record.id for h in hits][:50] == [f"rec-{i:06d}" for i in expected[:50]]
    assert len({h.record.id for h in hits}) == 300
    scores = [h.score for h in hits]
    assert scores == sorted(scores, reverse=True)
    np.testing.assert_array_equal(hits[0].record.embedding, vecs[expected[0]])


def test_search_with_position_and_time_filters(store):
    rng = np.random.default_rng(3)
    n = 400
    xy = rng.uniform(-50, 50, size=(n, 2))
    vecs = rng.normal(size=(n, DIM)).astype(np.float32)
    vecs /= np.linalg.norm(vecs, axis=1, keepdims=True)
    times = 1_700_000_000.0 + np.arange(n) * 3.0
    # two records exactly on the box and window edges must be kept (inclusive bounds)
    xy[0] = (-10.0, 20.0)
    xy[1] = (10.0, -20.0)
    times[0], times[1] = 1_700_000_300.0, 1_700_000_900.0
    store.add([record(i, x=xy[i, 0], y=xy[i, 1], t=times[i], emb=vecs[i]) for i in range(n)])
    query = unit(rng.normal(size=DIM))
    flt = Filter(
        x_min=-10.0, x_max=10.0, y_min=-20.0, y_max=20.0, time_min=1_700_000_300.0, time_max=1_700_000_900.0
    )
    inside = (
        (xy[:, 0] >= -10) & (xy[:, 0] <= 10) & (xy[:, 1] >= -20) & (xy[:, 1] <= 20)
        & (times >= 1_700_000_300.0) & (times <= 1_700_000_900.0)
    )  # fmt: skip
    assert inside[0] and inside[1]
    scores = np.where(inside, vecs @ query, -np.inf)
    expected = [f"rec-{i:06d}" for i in np.argsort(-scores)[: int(inside.sum())]]
    hits = store.search(query, 200, flt)
    assert [h.record.id for h in hits] == expected
    window = (times >= 1_700_000_300.0) & (times <= 1_700_000_900.0)
    top = store.search(query, 5, Filter(time_min=1_700_000_300.0, time_max=1_700_000_900.0))
    assert [h.record.id for h in top] == [
        f"rec-{i:06d}" for i in np.argsort(-np.where(window, vecs @ query, -np.inf))[:5]
    ]
    around = store.search(query, 500, Filter.around(0.0, 0.0, 15.0))
    assert {h.record.id for h in around} == {
        f"rec-{i:06d}" for i in np.flatnonzero((np.abs(xy) <= 15.0).all(axis=1))
    }
    assert len(store.search(query, 500, Filter(time_max=float("inf")))) == n
    assert store.search(query, 5, Filter(x_min=float("inf"))) == []
    with pytest.raises(StoreError, match="NaN"):
        store.search(query, 5, Filter(x_min=float("nan")))


# ---- spatial queries -----------------------------------------------------------------------


def test_within_is_exact_against_brute_force(store):
    rng = np.random.default_rng(11)
    n = 500
    xy = np.cumsum(rng.normal(scale=2.0, size=(n, 2)), axis=0)
    times = rng.permutation(n).astype(float) * 2.0
    cx, cy = xy[n // 2]
    # records exactly on circles of radius 5 and 20 around the centre (Pythagorean offsets)
    on_edge = [(5, 0), (0, -5), (3, 4), (-4, -3), (20, 0), (-12, 16), (16, -12), (0, 20)]
    for j, (dx, dy) in enumerate(on_edge):
        xy[j] = (cx + dx, cy + dy)
    store.add([record(i, x=xy[i, 0], y=xy[i, 1], t=times[i]) for i in range(n)])
    dist = np.hypot(xy[:, 0] - cx, xy[:, 1] - cy)
    for j, (dx, dy) in enumerate(on_edge):
        assert dist[j] == np.hypot(dx, dy)  # the offsets survive float rounding exactly
    for radius in (0.0, 1.0, 5.0, 12.5, 20.0, 60.0):
        expected = {f"rec-{i:06d}" for i in np.flatnonzero(dist <= radius)}
        got = store.within(cx, cy, radius)
        assert {r.id for r in got} == expected, radius
        assert len(got) == len(expected)
        assert [r.time for r in got] == sorted(r.time for r in got)
    assert not {"rec-000000", "rec-000002"} & {r.id for r in store.within(cx, cy, 4.999999)}
    window = (times >= 100.0) & (times <= 400.0)
    got = store.within(cx, cy, 20.0, time_min=100.0, time_max=400.0)
    assert {r.id for r in got} == {f"rec-{i:06d}" for i in np.flatnonzero((dist <= 20.0) & window)}
    assert len(store.within(cx, cy, 1e9)) == n  # more than any single Milvus query returns
    with pytest.raises(StoreError, match="radius"):
        store.within(cx, cy, -1.0)


def test_positions_and_captions_are_sorted_by_time(store):
    rng = np.random.default_rng(5)
    times = rng.permutation(200).astype(float) + 0.5
    store.add([record(i, x=float(i), y=-float(i), t=times[i], z=0.25) for i in range(200)])
    ids, xyz, t = store.positions()
    assert xyz.shape == (200, 3) and t.shape == (200,)
    assert list(t) == sorted(times)
    for k in (0, 57, 199):
        i = int(ids[k].split("-")[1])
        assert tuple(xyz[k]) == (float(i), -float(i), 0.25) and t[k] == times[i]
    cap_ids, caps = store.captions()
    assert cap_ids == ids and caps == [f"caption {int(i.split('-')[1])}" for i in ids]
    store.add([record(500, x=1.0, t=-1.0)])
    ids, _, t = store.positions()
    assert ids[0] == "rec-000500" and len(ids) == 201
    xyz[0, 0] = 1e6  # positions() hands out copies
    assert store.positions()[1][0, 0] != 1e6


def test_empty_store(store):
    ids, xyz, t = store.positions()
    assert ids == [] and xyz.shape == (0, 3) and t.shape == (0,)
    assert store.within(0.0, 0.0, 10.0) == []
    assert store.search(unit(np.ones(DIM)), 5) == []
    assert store.search_text("anything", 5) == []
    assert store.hybrid_search(unit(np.ones(DIM)), "anything", 5) == []
    assert store.captions() == ([], [])


# ---- text and hybrid search ----------------------------------------------------------------

POLICE = "a bright yellow emergency call box labeled POLICE HELP"


def haystack(n: int = 60) -> tuple[list[MemoryRecord], np.ndarray]:
    """``n`` corridor records, one of them the police call box, whose embedding is far from the
    query: dense search ranks it last, its words make BM25 rank it first."""
    rng = np.random.default_rng(21)
    query = unit(np.eye(DIM)[0])
    recs = []
    for i in range(n):
        if i == 17:
            emb, caption = -query, POLICE
        else:
            emb = unit(query + 0.8 * rng.normal(size=DIM))
            caption = f"a grey corridor with white walls and door number {i}"
        recs.append(record(i, x=float(i), emb=emb, caption=caption))
    return recs, query


def test_text_search_scores_by_bm25_and_filters(store):
    recs, _ = haystack()
    recs[30] = record(30, x=30.0, caption="a yellow bench next to a yellow sign")
    store.add(recs)
    hits = store.search_text("yellow police call pole", 10)
    assert [h.record.id for h in hits] == ["rec-000017", "rec-000030"]
    assert hits[0].score > hits[1].score > 0
    assert hits[0].dense is None and hits[0].lexical is None
    assert_same(recs[17], hits[0].record)
    assert [h.record.id for h in store.search_text("POLICE", 10, Filter(x_min=20.0))] == []
    assert [h.record.id for h in store.search_text("yellow", 10, Filter(x_min=20.0))] == ["rec-000030"]
    assert store.search_text("zeppelin", 10) == []
    assert store.search_text("yellow", 0) == []


def test_hybrid_finds_a_caption_dense_ranks_low(store):
    recs, query = haystack()
    store.add(recs)
    dense = [h.record.id for h in store.search(query, len(recs))]
    assert dense[-1] == "rec-000017"  # dense alone ranks it last
    for fusion in ("rrf", "weighted"):
        hits = store.hybrid_search(query, "yellow police call pole", 5, fusion=fusion)
        assert "rec-000017" in [h.record.id for h in hits], fusion
        hit = next(h for h in hits if h.record.id == "rec-000017")
        assert hit.dense == pytest.approx(-1.0, abs=1e-6)
        assert hit.lexical is not None and hit.lexical > 0
        assert [h.score for h in hits] == sorted((h.score for h in hits), reverse=True)
        for h in hits:  # every hit carries its dense similarity
            assert h.dense == pytest.approx(float(np.dot(h.record.embedding, query)), abs=1e-6)
    # RRF: first of the text ranking and absent from the dense candidates: 1 / (60 + 1), the
    # same as the dense winner, which no caption word matches
    rrf = {h.record.id: h.score for h in store.hybrid_search(query, "yellow police call pole", 5)}
    assert rrf["rec-000017"] == pytest.approx(1 / 61)
    assert rrf[dense[0]] == pytest.approx(1 / 61)
    # weighted with all weight on the dense term gives the dense order back
    dense_only = store.hybrid_search(query, "yellow police call pole", 5, fusion="weighted", dense_weight=1.0)
    assert [h.record.id for h in dense_only] == dense[:5]


def test_hybrid_with_blank_text_or_filter(store):
    recs, query = haystack()
    store.add(recs)
    plain = store.search(query, 5)
    blank = store.hybrid_search(query, "   ", 5)
    assert [(h.record.id, h.score, h.dense) for h in blank] == [
        (h.record.id, h.score, h.score) for h in plain
    ]
    hits = store.hybrid_search(query, "police", 5, Filter(x_max=10.0))
    assert hits and all(h.record.x <= 10.0 for h in hits)
    assert "rec-000017" not in {h.record.id for h in hits}
    with pytest.raises(StoreError, match="fusion"):
        store.hybrid_search(query, "police", 5, fusion="borda")
    with pytest.raises(StoreError, match="dense_weight"):
        store.hybrid_search(query, "police", 5, fusion="weighted", dense_weight=1.5)


def test_a_store_without_text_index_searches_dense_and_says_so(old_store):
    recs, query = haystack()
    old_store.add(recs)
    assert old_store.supports_text is False
    assert old_store.count() == len(recs)
    with pytest.raises(StoreError, match="text search is unavailable"):
        old_store.search_text("police", 5)
    hits = old_store.hybrid_search(query, "yellow police call pole", 5)  # never raises
    plain = old_store.search(query, 5)
    assert [(h.record.id, h.score) for h in hits] == [(h.record.id, h.score) for h in plain]
    assert all(h.dense == h.score and h.lexical is None for h in hits)
    assert len(old_store.captions()[0]) == len(recs)
    assert [r.id for r in old_store.within(17.0, 0.0, 0.5)] == ["rec-000017"]


def test_the_in_memory_fixture_with_a_real_embedder(in_memory_store):
    """The conftest fixture: a fresh 64-d store; with the hashing embedder, whose similarity follows
    shared words, a long caption is diluted and BM25 brings it back."""
    from metamemory.backends.registry import resolve

    assert in_memory_store.count() == 0 and in_memory_store.dimension == 64
    embedder = resolve("embedder", "fake:hash-64")
    captions = [f"a yellow box with a yellow call sign near door {i}" for i in range(30)]
    captions.append(
        "a wide hall with many chairs, tables, posters and plants, a lift, stairs and windows, "
        "and at the far end an emergency call box labeled POLICE"
    )
    vectors = embedder.embed(captions)
    in_memory_store.add(
        [record(i, caption=c, emb=v) for i, (c, v) in enumerate(zip(captions, vectors, strict=True))]
    )
    target = "yellow police call box"
    query = embedder.embed_one(target)
    dense = [h.record.id for h in in_memory_store.search(query, 31)]
    assert dense[-1] == "rec-000030"  # last by embedding: its few matching words are diluted
    hybrid = [h.record.id for h in in_memory_store.hybrid_search(query, target, 3)]
    assert "rec-000030" in hybrid  # "police" is rare, so BM25 ranks it first
