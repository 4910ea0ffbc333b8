"""Writes in column batches: a Lite file's new ids are inserted, stored ones upserted, and a text
row left over by a write killed before its main row is replaced, never doubled."""

from __future__ import annotations

from dataclasses import replace

import pytest
from store_helpers import DIM, fresh_name, record

from metamemory.store import bulk
from metamemory.store.filters import id_expr
from metamemory.store.milvus import MilvusStore
from metamemory.store.schema import TEXT_FIELDS


@pytest.fixture
def ops(monkeypatch):
    """(op, collection, rows) of every column write."""
    seen: list[tuple[str, str, int]] = []
    write = bulk.ColumnWriter.write

    def spy(self, op, collection, rows):
        seen.append((op, collection, len(rows)))
        return write(self, op, collection, rows)

    monkeypatch.setattr(bulk.ColumnWriter, "write", spy)
    return seen


def _rows(store: MilvusStore, collection: str, ids: list[str]) -> list[dict]:
    return store._conn.client.query(collection, filter=id_expr(ids), output_fields=["id", "caption"])


def test_new_ids_are_inserted_stored_ones_upserted_and_counted_once(tmp_path, ops):
    with MilvusStore(str(tmp_path / "m.db"), DIM, collection=fresh_name("b")) as store:
        store.add([record(i) for i in range(30)])
        assert {op for op, _, _ in ops} == {"insert"}
        ops.clear()
        # 10 stored (new captions), 10 new
        store.add([replace(record(i), caption=f"again {i}") for i in range(20, 40)])
        names = (store.collection, store._conn.text_collection)
        assert sorted(ops) == sorted((op, name, 10) for op in ("insert", "upsert") for name in names)
        assert store.count() == 40
        ids = [f"rec-{i:06d}" for i in range(40)]
        for name in (store.collection, store._conn.text_collection):
            rows = _rows(store, name, ids)
            assert sorted(r["id"] for r in rows) == ids  # each once
            assert {r["id"]: r["caption"] for r in rows}["rec-000025"] == "again 25"
        assert {h.record.id for h in store.search_text("again", 50)} == set(ids[20:])


def test_a_text_row_left_by_a_killed_write_is_replaced_not_doubled(tmp_path):
    with MilvusStore(str(tmp_path / "m.db"), DIM, collection=fresh_name("k")) as store:
        orphan = record(7, caption="old words")
        row = {"id": orphan.id, "caption": orphan.caption, "x": 0.0, "y": 0.0, "time": 7.0}
        store._conn.client.insert(store._conn.text_collection, [{f: row[f] for f in TEXT_FIELDS}])
        assert store.count() == 0  # the main row never came
        store.add([replace(orphan, caption="new words")])
        rows = _rows(store, store._conn.text_collection, [orphan.id])
        assert [(r["id"], r["caption"]) for r in rows] == [(orphan.id, "new words")]
        assert [h.record.id for h in store.search_text("words", 5)] == [orphan.id]


def test_a_server_store_upserts_everything(milvus_server, ops):
    with MilvusStore(milvus_server, DIM, collection=fresh_name("s")) as store:
        store.add([record(i) for i in range(5)])
        store.add([record(i) for i in range(5)])
        assert {op for op, _, _ in ops} == {"upsert"}
        assert store.count() == 5
