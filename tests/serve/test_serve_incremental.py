"""What the service keeps current by itself while segments arrive, checked against recomputing it:
the word statistics (updated per write, never rescanned), the topological map (extended, saved
lazily), batched posts (one store write), and asks of clients that hung up (cancelled)."""

from __future__ import annotations

import asyncio
import json
import threading
from concurrent.futures import Future

import numpy as np
from serve_helpers import entry

from metamemory.serve.service import MemoryService

HAND_COUNT = 96


def _rescan(memory):
    from metamemory.tools.caption_words import all_captions, compute_stats

    return compute_stats(all_captions(memory.store))


def test_word_counts_equal_the_tools_statistics():
    from metamemory.serve.wordstats import WordCounts
    from metamemory.tools.caption_words import compute_stats

    captions = [
        "a red chair by the door",
        "A red chair by the door",
        "the gym's blue mats",
        "",
        "a red chair by the door",
    ]
    counts = WordCounts()
    counts.add(captions[:2])
    counts.add(captions[2:])
    stats, full = counts.stats(), compute_stats(captions)
    assert stats.idf == full.idf and stats.vocabulary == full.vocabulary


def test_writes_update_the_word_statistics_without_a_rescan(service, monkeypatch):
    from metamemory.tools import caption_words

    service.warm_up()
    calls = []
    real = caption_words.compute_stats
    monkeypatch.setattr(caption_words, "compute_stats", lambda captions: calls.append(1) or real(captions))
    service.add_segments([entry(i, f"a tall {['red', 'green'][i % 2]} kiosk number {i}") for i in range(4)])
    service.add_segments([entry(9, "a vending machine")])
    got = caption_words.caption_stats(service.opened)
    assert calls == []  # filed by the writes: no ask rescans the captions
    monkeypatch.setattr(caption_words, "compute_stats", real)
    full = _rescan(service.opened)
    assert got.idf == full.idf and got.vocabulary == full.vocabulary
    assert "kiosk" in got.vocabulary
    # only the current statistics of this memory are kept
    assert caption_words.CAPTION_STATS.counts(str(service.opened.root)) == [HAND_COUNT + 5]


def test_a_failed_write_withdraws_its_word_statistics(service, monkeypatch):
    import pytest

    from metamemory.errors import StoreError
    from metamemory.serve.errors import IngestFailedError
    from metamemory.tools import caption_words

    service.warm_up()
    store = service.opened.store

    def broken(records):
        raise StoreError("disk full")

    monkeypatch.setattr(store, "add", broken)
    with pytest.raises(IngestFailedError):
        service.add_segments([entry(1, "a golden harp")])
    assert caption_words.CAPTION_STATS.get(str(service.opened.root), HAND_COUNT + 1) is None
    monkeypatch.undo()
    service.add_segments([entry(2, "a silver flute")])  # counted again from the store
    got = caption_words.caption_stats(service.opened)
    assert "harp" not in got.vocabulary and "flute" in got.vocabulary
    assert got.idf == _rescan(service.opened).idf


def test_a_batch_post_is_one_store_write_without_duplicates(service, monkeypatch):
    store = service.opened.store
    writes = []
    real = store.add
    monkeypatch.setattr(store, "add", lambda records: writes.append(list(records)) or real(records))
    batch = [entry(i) for i in range(20)] + [entry(3), entry(7)]  # two repeats inside the request
    got = service.add_segments(batch)
    assert len(writes) == 1 and len(writes[0]) == 20 == len(got["added"])
    assert len({r.id for r in writes[0]}) == 20
    again = service.add_segments(batch[:10] + [entry(30)])
    assert len(writes) == 2 and [r.id for r in writes[1]] == again["added"] and len(again["added"]) == 1
    ids, _, _ = store.positions()
    assert len(ids) == len(set(ids)) == HAND_COUNT + 21


def _same_map(a, b):
    assert a.ids == b.ids
    assert np.array_equal(a.positions, b.positions)
    assert (a.graph != b.graph).nnz == 0
    assert np.array_equal(a.components(), b.components())


def test_the_served_map_is_extended_in_memory_as_a_rebuild_and_saved_lazily(service, tmp_path):
    from metamemory.memory_dir import TOPOMAP_FILE
    from metamemory.serve.livemap import recordings_of
    from metamemory.topomap import TopoMap

    memory = service.opened
    before = memory.topomap()
    path = memory.root / TOPOMAP_FILE
    stamp = path.stat().st_mtime_ns if path.exists() else None

    # off the hand memory's grid: no exactly tied neighbour distances (TopoMap.add equals a rebuild
    # up to the order of those)
    def at(i: int) -> list[float]:
        return [1.37 * i + 0.113, 2.29 + 0.31 * (i % 3) + 0.017 * i]

    service.add_segments([entry(i, position=at(i)) for i in range(12)])
    service.add_segments([entry(40 + i, position=at(40 + i)) for i in range(3)])
    after = memory.topomap()
    assert after is memory.topomap()  # unchanged store: the same map
    assert len(before) == HAND_COUNT and len(after) == HAND_COUNT + 15  # the held map is not mutated
    assert service._livemap.extensions == 1 and service._livemap.rebuilds == 0  # two writes, one extension
    ids, xyz, times = memory.store.positions()
    _same_map(after, TopoMap.build(ids, xyz, times, recordings_of(ids)))
    # not written on every write: only by save() (every SAVE_SECONDS, and at the close)
    assert (path.stat().st_mtime_ns if path.exists() else None) == stamp
    service.save()
    reloaded = TopoMap.load_or_build(path, ids, xyz, times, recordings_of(ids))
    _same_map(reloaded, after)
    assert not service._livemap.save(path)  # nothing changed since


def test_an_ask_whose_client_hung_up_is_cancelled():
    from metamemory.serve.app import answer_or_drop

    class Gone:
        async def receive(self):
            await asyncio.sleep(0.01)
            return {"type": "http.disconnect"}

    class Waiting:
        async def receive(self):
            await asyncio.sleep(3600)

    queued: Future = Future()
    reply = asyncio.run(answer_or_drop(queued, Gone()))
    assert queued.cancelled() and reply.status_code == 499

    done: Future = Future()
    threading.Timer(0.05, lambda: done.set_result({"answer": 1})).start()
    assert asyncio.run(answer_or_drop(done, Waiting())) == {"answer": 1}


def test_a_queued_ask_of_a_client_that_hung_up_never_runs(hand_memory, monkeypatch):
    started = threading.Event()
    release = threading.Event()
    ran = []
    with MemoryService(hand_memory, workers=1) as svc:
        real = svc._answer

        def answer(question, at, *rest):
            ran.append(question)
            started.set()
            if question == "first":
                release.wait(10)
                return {"q": question}
            return real(question, at, *rest)

        monkeypatch.setattr(svc, "_answer", answer)
        first = svc.submit_ask("first")
        assert started.wait(10)
        second = svc.submit_ask("second")
        assert second.cancel()  # what answer_or_drop does when its client is gone
        release.set()
        assert first.result(10) == {"q": "first"}
        svc.submit_ask("Where is the gym?").result(30)
        assert ran == ["first", "Where is the gym?"]
        assert json.dumps(svc.status()["asks"])  # the slot of the cancelled ask was given back
