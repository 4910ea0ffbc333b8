"""The offline sentence-transformers embedder."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from metamemory.backends import resolve
from metamemory.backends.sentence_transformers import SentenceTransformerEmbedder
from metamemory.errors import BackendError


def test_models_that_are_not_on_disk_are_refused_without_downloading():
    with pytest.raises(BackendError, match="not available offline.*path=/path/to/model"):
        resolve("embedder", "st:mixedbread-ai/mxbai-embed-large-v1")


def test_local_folder_by_path_or_option(tmp_path):
    folder = tmp_path / "my-model"
    folder.mkdir()
    by_path = resolve("embedder", f"st:{folder}")
    assert by_path.name == "st:my-model" and by_path._model is None
    by_option = resolve("embedder", "st:mixedbread-ai/mxbai-embed-large-v1", path=str(folder))
    assert by_option.name == "st:mixedbread-ai/mxbai-embed-large-v1"
    with pytest.raises(BackendError, match="is not a directory"):
        resolve("embedder", "st:x", path=str(tmp_path / "missing"))


def test_missing_package_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "sentence_transformers", None)
    with pytest.raises(BackendError, match=r"pip install 'metamemory\[st-export\]'.*runtime numpy"):
        SentenceTransformerEmbedder(runtime="torch").embed(["x"])


def test_broken_local_folder_is_a_clear_error(tmp_path, monkeypatch):
    class Broken:
        def __init__(self, *args, **kwargs):
            raise OSError("no modules.json")

    fake_module = type(sys)("sentence_transformers")
    fake_module.SentenceTransformer = Broken
    monkeypatch.setitem(sys.modules, "sentence_transformers", fake_module)
    embedder = resolve("embedder", f"st:{tmp_path}")
    with pytest.raises(BackendError, match="cannot load .*no modules.json"):
        embedder.embed(["x"])


@pytest.mark.slow
def test_bundled_minilm_loads_offline_and_ranks_sensibly(monkeypatch):
    """Through sentence-transformers (the fallback runtime); test_onnx_embedder checks ONNX against it."""
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    embedder = resolve("embedder", "st:all-MiniLM-L6-v2", runtime="torch")
    chair, room, parking = embedder.embed(["a red chair", "red chair in a room", "parking lot"])
    assert embedder.dimension == 384
    assert chair.shape == (384,) and chair.dtype == np.float32
    for v in (chair, room, parking):
        assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-5)
    assert chair @ room > chair @ parking + 0.2
    assert embedder.usage.calls == 1 and embedder.active_runtime == "torch"
