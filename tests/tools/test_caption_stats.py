"""Caption word statistics: computed once, kept beside the memory, recomputed when it grows."""

from __future__ import annotations

import json

from metamemory.tools import caption_words
from metamemory.tools.caption_words import CAPTION_STATS, STATS_FILE, caption_stats


def test_stats_are_kept_on_disk_and_follow_the_memory_size(hand_memory, monkeypatch):
    stats = caption_stats(hand_memory)
    assert stats.vocabulary["vending"] >= 4 and stats.idf["refrigerator"] > stats.idf["corridor"]
    saved = json.loads((hand_memory.root / STATS_FILE).read_text())
    assert saved["count"] == hand_memory.store.count()
    CAPTION_STATS.clear()  # a new process: read back, not recomputed
    monkeypatch.setattr(caption_words, "all_captions", lambda store: (_ for _ in ()).throw(AssertionError("scanned")))
    assert caption_stats(hand_memory).vocabulary == stats.vocabulary


def test_a_stale_or_damaged_file_is_recomputed(hand_memory):
    (hand_memory.root / STATS_FILE).write_text(json.dumps({"count": 1, "idf": {}, "vocabulary": {"x": 1}}))
    CAPTION_STATS.clear()
    assert "vending" in caption_stats(hand_memory).vocabulary
    (hand_memory.root / STATS_FILE).write_text("{damaged")
    CAPTION_STATS.clear()
    assert "vending" in caption_stats(hand_memory).vocabulary
