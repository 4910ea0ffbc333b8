"""Tool latency excluding model calls: SSR, SRR and MI at 10k / 100k (/ 1M) memories.

Synthetic memories: positions along a long smooth random-walk trajectory (1 m/s, one memory per
3 s), random unit 384-d embeddings, captions of 8-20 words drawn from a 60-word vocabulary; stored
in Milvus Lite as a real build would. The query embedding comes from the fake hashing embedder and
there is no VLM, so the numbers are the tools' own cost (store queries, map, features, rendering),
not model inference.

Retrieval is measured in one run, interleaved query by query so that machine load hits all alike:

* reference: SSR on a memory with the schema from before hybrid retrieval (dense only);
* SSR with hybrid retrieval (dense + BM25, RRF), its dense part from the in-process vector cache
  (the default for a Lite file once the embeddings are loaded), and with both parts on Milvus
  (what runs while the cache loads, and on a server);
* Milvus' own ``hybrid_search`` with ``RRFRanker`` (the library route, for comparison);
* an exact numpy top-10 over the same vectors.

Beside today's paths, the ones before issue 21 in the same run (:mod:`query_paths`): SRR through
the x-slab scan (and a scan of every row) instead of the KD-tree, MI through the whole-graph
Dijkstra instead of the bounded one (campus-wide and local questions), and the fill as row-by-row
upserts (into a second memory, at most OLD_FILL_MAX records) instead of column batches that
insert new ids. The machine's load
average is printed with the tables.

    python benchmarks/query.py [--sizes 10000,100000] [--with-1m] [--repeats 20]

Targets (issue 3) at 100k on a 2-core machine: SSR <= 50 ms, SRR <= 20 ms, MI with the map cached
<= 200 ms; at 1M the map builds in under a minute and memory stays under 4 GB. Hybrid retrieval:
SSR and SRR within 10 % of the reference. Issue 21 at 1M: SRR <= 5 ms, MI <= 150 ms, a fill of
>= 10k segments/s. ``--with-1m`` fills two 1M memories and the before-path's 100k (at ~4k
segments/s here, about 10 minutes of filling on a 2-core machine).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np

from metamemory import Memory, MemoryRecord
from metamemory.backends.fake import FakeEmbedder
from metamemory.store.bulk import ColumnWriter
from metamemory.store.milvus import MilvusStore
from metamemory.store.schema import create_one_collection
from metamemory.store.spatial import PointIndex
from metamemory.tools.context import ToolContext
from metamemory.tools.mi import memory_integration
from metamemory.tools.srr import range_retrieval
from metamemory.tools.ssr import semantic_retrieval
from query_paths import ScanIndex, SlabIndex, mi_search, upsert_rows
from synthetic import caption

DIM = 384


def trajectory(n: int, seed: int = 0) -> np.ndarray:
    """A smooth random walk, 3 m between consecutive memories, folded into a ~1 km square campus."""
    rng = np.random.default_rng(seed)
    heading = np.cumsum(rng.normal(0, 0.15, size=n))
    steps = 3.0 * np.stack([np.cos(heading), np.sin(heading)], axis=1)
    xy = np.cumsum(steps, axis=0)
    span = 1000.0
    xy = np.abs((xy + span) % (2 * span) - span)  # reflect into [0, span]
    return xy


def make_memory(
    root: Path, n: int, text_index: bool = True, old_fill: bool = False
) -> tuple[Memory, np.ndarray, list[str], float]:
    """A memory of ``n`` synthetic records, their (n, 384) embeddings and captions, and the
    seconds the writes took. ``text_index`` False gives the schema from before hybrid retrieval
    (the reference); ``old_fill`` writes as stores did before issue 21 (row-by-row upserts)."""
    embedder = FakeEmbedder(f"hash-{DIM}")
    memory = Memory.create(root, embedder.name, DIM, embedder=embedder)
    MilvusStore(memory.store_uri, DIM, text_index=text_index).close()  # create the collection
    rng = np.random.default_rng(1)
    words = np.random.default_rng(3)
    xy = trajectory(n)
    vectors = rng.normal(size=(n, DIM)).astype(np.float32)
    vectors /= np.linalg.norm(vectors, axis=1, keepdims=True)
    captions = [caption(words, f"memory {i}") for i in range(n)]
    batch = 5000
    write = partial(upsert_rows, memory.store) if old_fill else memory.store.add
    t = time.perf_counter()
    for start in range(0, n, batch):
        stop = min(n, start + batch)
        write(
            [
                MemoryRecord(
                    f"bench-{i:07d}",
                    captions[i],
                    vectors[i],
                    3.0 * i,
                    3.0 * i - 1.5,
                    3.0 * i + 1.5,
                    float(xy[i, 0]),
                    float(xy[i, 1]),
                    recording_id="bench",
                    segment_index=i,
                )
                for i in range(start, stop)
            ]
        )
    return memory, vectors, captions, time.perf_counter() - t


def library_collection(store: MilvusStore, vectors: np.ndarray, captions: list[str]) -> str:
    """The same records in one collection with a dense and a BM25 field, as Milvus' own
    hybrid_search needs them (in the reference memory's file: it is not used otherwise)."""
    import pymilvus

    client, name = store._conn.client, "library_hybrid"
    create_one_collection(client, pymilvus, name, DIM)
    writer = ColumnWriter(store._conn)  # a new collection: inserts, in column batches (1M: minutes)
    for s in range(0, len(captions), 1000):
        rows = [
            {"id": f"bench-{i:07d}", "embedding": vectors[i], "caption": captions[i]}
            for i in range(s, min(len(captions), s + 1000))
        ]
        writer.write("insert", name, rows)
    return name


class _View:
    """The memory as a tool sees it, with its store swapped for one retrieval route."""

    def __init__(self, memory: Memory, store: object) -> None:
        self._memory = memory
        self.store = store

    def __getattr__(self, name: str):
        return getattr(self._memory, name)


class _Route:
    """SSR's store.search(vector, k, filter), as the dense search of ``store`` or, with a target,
    routed to its hybrid_search(vector, target, ...).

    SSR on this branch searches dense only; this measures it with hybrid retrieval. It says it has
    no text search, so an SSR that calls hybrid_search itself goes through search() here as well.
    """

    supports_text = False

    def __init__(self, store: MilvusStore, target: str | None = None) -> None:
        self._store = store
        self.target = target

    def search(self, vector, k, filter=None):
        if self.target is None:
            return self._store.search(vector, k, filter)
        return self._store.hybrid_search(vector, self.target, k, filter)

    def __getattr__(self, name: str):
        return getattr(self._store, name)


GAP_S = 0.2
#: the fill as before (row-by-row upserts, slowing as the memory grows) is timed on at most this
#: many records (at 1M it would take about half an hour)
OLD_FILL_MAX = 100_000
#: how far from the start a local MI question's end and candidates lie (m)
LOCAL_M = 100.0


def interleaved(fns: dict[str, object], repeats: int) -> dict[str, float]:
    """Median ms of each function, called in turn (query by query, the order reversed every other
    round), after one warm-up call each.

    Calls are GAP_S apart, as tool calls are (model calls come between them): numpy's BLAS threads
    spin for a while after a matrix product, and would otherwise slow whatever Milvus call comes
    next on a 2-core machine (measured here: a dense search right after one took ~5x longer).
    """
    for fn in fns.values():
        fn()
    samples: dict[str, list[float]] = {name: [] for name in fns}
    names = list(fns)
    for r in range(repeats):
        for name in names if r % 2 == 0 else names[::-1]:  # no route always runs first
            fn = fns[name]
            time.sleep(GAP_S)
            t = time.perf_counter()
            fn()
            samples[name].append(time.perf_counter() - t)
    return {name: 1000 * statistics.median(v) for name, v in samples.items()}


def timed(fn, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t)
    return 1000 * statistics.median(samples)


class _IndexSwitch:
    """SRR's ``within`` through one of the index kinds, in every record cache of a store, each
    index built once (no writes come while SRR is timed)."""

    def __init__(self, store: MilvusStore) -> None:
        self._caches = list(store._shared.positions.values()) + [
            p.cache for p in store._shared.vectors.values()
        ]
        self._built: dict[tuple[str, int], object] = {}

    def use(self, kind: type) -> None:
        for c in self._caches:
            key = (kind.__name__, id(c))
            if key not in self._built:
                self._built[key] = kind(c.arrays()[1])
            c._index = self._built[key]


def run(n: int, repeats: int, work: Path) -> dict[str, float]:
    memory, vectors, captions, fill = make_memory(work / f"mem-{n}", n)
    n_old = min(n, OLD_FILL_MAX)
    old, _, _, fill_old = make_memory(work / f"old-{n}", n_old, old_fill=True)
    assert old.store.count() == n_old and memory.store.count() == n
    old.close()
    reference, _, _, fill_ref = make_memory(work / f"ref-{n}", n, text_index=False)
    assert memory.store.supports_text and not reference.store.supports_text
    ctx = ToolContext(memory)
    xy = trajectory(n)
    rng = np.random.default_rng(2)
    centres = xy[rng.integers(0, n, size=repeats)]
    it = iter(range(10**9))

    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t = time.perf_counter()
    memory.topomap()
    map_build = time.perf_counter() - t
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss

    store = memory.store
    assert isinstance(store, MilvusStore)
    t = time.perf_counter()
    # off above VECTOR_CACHE_MAX_BYTES of embeddings (1M x 384): then "cache" below is on Milvus too
    vector_load = time.perf_counter() - t if store.load_vectors(timeout=600) else float("nan")
    # the same file, without the vector cache: both parts of the hybrid search on Milvus
    on_milvus = MilvusStore(memory.store_uri, DIM, vector_cache=False)
    target = "a red chair next to a vending machine"
    ref_ctx = ToolContext(reference)
    dense_ctx = ToolContext(_View(memory, _Route(store)))
    cache_ctx = ToolContext(_View(memory, _Route(store, target)))
    milvus_ctx = ToolContext(_View(memory, _Route(on_milvus, target)))
    query = np.asarray(memory.embedder.embed_one(target), dtype=np.float32)

    library = library_collection(reference.store, vectors, captions)

    def milvus_hybrid() -> None:
        from pymilvus import AnnSearchRequest, RRFRanker

        reqs = [
            AnnSearchRequest([query], "embedding", {"metric_type": "IP"}, 20),
            AnnSearchRequest([target], "sparse", {"metric_type": "BM25"}, 20),
        ]
        reference.store._conn.client.hybrid_search(
            library, reqs, RRFRanker(60), limit=10, output_fields=["*"]
        )

    def numpy_top10() -> None:
        s = vectors @ query
        top = np.argpartition(-s, 10)[:10]
        top[np.argsort(-s[top])]

    ssr = interleaved(
        {
            "reference": lambda: semantic_retrieval(ref_ctx, target, k=10),
            "dense_new": lambda: semantic_retrieval(dense_ctx, target, k=10),
            "cache": lambda: semantic_retrieval(cache_ctx, target, k=10),
            "milvus": lambda: semantic_retrieval(milvus_ctx, target, k=10),
            "milvus_hybrid_search": milvus_hybrid,
            "numpy": numpy_top10,
        },
        repeats,
    )
    on_milvus.close()
    reference.close()

    # SRR: the same calls through today's KD-tree, the x-slab before it, and a scan of every row
    switch = _IndexSwitch(store)

    def srr(kind: type):
        def call() -> None:
            switch.use(kind)
            range_retrieval(ctx, *centres[next(it) % repeats], 10.0, "chair", k=10)

        return call

    srr_ms = interleaved({"tree": srr(PointIndex), "slab": srr(SlabIndex), "scan": srr(ScanIndex)}, repeats)
    switch.use(PointIndex)

    # MI: the same questions through today's bounded search and the whole-graph search before it,
    # campus-wide (start, end and 8 candidates anywhere) and local (end and candidates within
    # LOCAL_M of the start); the searches' memo is cleared before every call
    def mi_question(local: bool) -> tuple[list, list, list]:
        s = centres[int(rng.integers(0, repeats))]
        if local:
            e, cands = s + rng.uniform(-LOCAL_M, LOCAL_M, 2), s + rng.uniform(-LOCAL_M, LOCAL_M, (8, 2))
        else:
            e, cands = xy[rng.integers(0, n)], xy[rng.integers(0, n, size=8)]
        point = lambda p: {"x": float(p[0]), "y": float(p[1])}  # noqa: E731
        return [point(s)], [point(e)], [point(c) for c in cands]

    mi_ms: dict[str, float] = {}
    for local in (False, True):
        questions = [mi_question(local) for _ in range(max(4, repeats // 2))]
        for old_search in (False, True):
            def mi(q=questions, old_search=old_search) -> None:
                s, e, c = q[next(it) % len(q)]
                with mi_search(old_search):
                    memory_integration(ctx, "q", starts=s, ends=e, candidates=c)

            name = ("local" if local else "campus") + ("_before" if old_search else "_now")
            mi()  # warm-up (the grid of the map's nodes is built at the first bounded search)
            mi_ms[name] = timed(mi, len(questions))
    memory.close()
    return {
        "n": n,
        "fill_s": fill,
        "fill_old_s": fill_old,
        "fill_old_n": n_old,
        "fill_ref_s": fill_ref,
        "ssr": ssr,
        "srr": srr_ms,
        "vector_load_s": vector_load,
        "vector_mb": vectors.nbytes / 2**20,
        "mi": mi_ms,
        "map_build_s": map_build,
        "map_rss_mb": (rss1 - rss0) / 1024,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="10000,100000")
    ap.add_argument(
        "--with-1m", action="store_true", help="also 1,000,000 memories (fills Milvus Lite: slow)"
    )
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",") if s]
    if args.with_1m:
        sizes.append(1_000_000)
    load = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            rows.append(run(n, args.repeats, Path(tmp)))
            r = rows[-1]
            print(
                f"n={n}: written in {r['fill_s']:.0f} s ({n / r['fill_s']:.0f} segments/s), "
                f"{r['fill_old_s']:.0f} s for {r['fill_old_n']:,} as row-by-row upserts as before "
                f"({r['fill_old_n'] / r['fill_old_s']:.0f}/s), "
                f"{r['fill_ref_s']:.0f} s the reference",
                flush=True,
            )
    after = os.getloadavg()
    print(f"\nload average (1, 5, 15 min): {load[0]:.1f} {load[1]:.1f} {load[2]:.1f} at the start, "
          f"{after[0]:.1f} {after[1]:.1f} {after[2]:.1f} at the end, on {os.cpu_count()} cores")  # fmt: skip

    def ratio(value: float, ref: float) -> str:
        return f"{value:.1f} ({value / ref:.2f}x)"

    print(f"\nRetrieval, median of {args.repeats} interleaved queries (ratio to the reference)\n")
    print(
        "| memories | SSR reference (dense, schema before hybrid) | SSR dense, new schema "
        "| SSR hybrid, dense part from the vector cache | SSR hybrid, both parts on Milvus "
        "| Milvus hybrid_search (RRFRanker, one collection with both fields) | numpy exact top-10 "
        "| vector cache load s | vector cache MB |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        q, ref = r["ssr"], r["ssr"]["reference"]
        print(
            f"| {r['n']:,} | {ref:.1f} | {ratio(q['dense_new'], ref)} | {ratio(q['cache'], ref)} "
            f"| {ratio(q['milvus'], ref)} "
            f"| {ratio(q['milvus_hybrid_search'], ref)} | {ratio(q['numpy'], ref)} "
            f"| {r['vector_load_s']:.1f} | {r['vector_mb']:.0f} |"
        )
    print(f"\nSRR (10 m, k=10), median ms of {args.repeats} interleaved calls (ratio to the x-slab before)\n")
    print("| memories | KD-tree (now) | x-slab scan (before) | scan of every row |")
    print("|---|---|---|---|")
    for r in rows:
        q = r["srr"]
        print(f"| {r['n']:,} | {ratio(q['tree'], q['slab'])} | {q['slab']:.1f} | {ratio(q['scan'], q['slab'])} |")
    print(
        f"\nMI (cached map, no VLM: the map is not drawn), median ms; campus: start, end and 8 "
        f"candidates anywhere; local: end and candidates within {LOCAL_M:.0f} m of the start\n"
    )
    print(
        "| memories | MI campus, bounded (now) | MI campus, whole graph (before) | MI local, bounded (now) "
        "| MI local, whole graph (before) | map build s | map RSS MB | peak RSS MB |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        m = r["mi"]
        print(
            f"| {r['n']:,} | {ratio(m['campus_now'], m['campus_before'])} | {m['campus_before']:.1f} "
            f"| {ratio(m['local_now'], m['local_before'])} | {m['local_before']:.1f} "
            f"| {r['map_build_s']:.1f} | {r['map_rss_mb']:.0f} | {r['peak_rss_mb']:.0f} |"
        )


if __name__ == "__main__":
    main()
