"""A captions file is built in large batches (one embedding call and one store write each), the
first ones small so that the first segments are stored, and recorded, soon."""

from __future__ import annotations

from metamemory.backends.registry import resolve
from metamemory.building import pipeline
from metamemory.building.pipeline import build_memory
from metamemory.memory import Memory
from metamemory.recordings import open_recording
from recording_fixtures import write_corridor_captions


def test_a_captions_file_is_embedded_and_stored_in_growing_batches(tmp_path, monkeypatch):
    monkeypatch.setattr(pipeline, "CAPTIONS_BATCH_SIZE", 100)
    n = 330
    captions = write_corridor_captions(tmp_path / "c.json", n=n, specials={i: f"place {i}" for i in range(n)})
    embedder = resolve("embedder", "fake:hash-8")
    sizes: list[int] = []
    embed = embedder.embed
    monkeypatch.setattr(embedder, "embed", lambda texts: sizes.append(len(texts)) or embed(texts))
    with Memory.create(tmp_path / "mem", embedder.name, embedder.dimension, embedder=embedder) as memory:
        stats = build_memory(open_recording(captions), memory, None, embedder, progress=False)
        assert stats.added == n and memory.store.count() == n
    assert sizes == [32, 64, 100, 100, 34]
