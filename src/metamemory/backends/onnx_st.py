"""Run an exported sentence-transformers model with ONNX Runtime and ``tokenizers``: no torch.

Importing sentence-transformers (and with it torch and transformers) takes 5-10 s here; ONNX
Runtime and tokenizers import in a fraction of a second. So a model is exported once, with torch
(:mod:`.onnx_export`), into a cache folder, and every later process only opens the ``.onnx`` file.

The cache folder is ``$METAMEMORY_CACHE_DIR``, else ``$XDG_CACHE_HOME/metamemory``, else
``~/.cache/metamemory``. A cached file is named after a SHA-256 digest of the model folder's
files, so changed weights (or tokenizer, or pooling config) never reuse a stale export.

The ``.onnx`` file is self-contained: besides the graph (transformer + the model's pooling and
normalisation modules, up to ``sentence_embedding``) its metadata holds the exact backend
tokenizer the sentence-transformers model used, its truncation length, padding and input names,
so this module rebuilds tokenisation without transformers.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import json
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..atomic import write_json
from .base import truncate_texts

if TYPE_CHECKING:
    import numpy as np

CACHE_ENV = "METAMEMORY_CACHE_DIR"
#: bump when the export changes what the file holds: older files are then ignored
EXPORT_VERSION = 1
#: the key of the JSON spec in the ONNX model's metadata
META_KEY = "metamemory"
#: tokenizer outputs the graph may take, by the name transformers gives them
_ENCODING_FIELDS = {"input_ids": "ids", "attention_mask": "attention_mask", "token_type_ids": "type_ids"}


def available() -> bool:
    """Whether ONNX Runtime and tokenizers are installed (checked without importing them)."""
    return all(importlib.util.find_spec(m) is not None for m in ("onnxruntime", "tokenizers"))


def cache_root() -> Path:
    """Where exports are kept (see the module docstring for the order of precedence)."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or "~/.cache"
    return Path(base).expanduser() / "metamemory"


def model_digest(model_dir: Path) -> str:
    """SHA-256 over every file of a model folder (relative path, size and contents), sorted by path."""
    digest = hashlib.sha256()
    files = sorted(p for p in model_dir.rglob("*") if p.is_file())
    if not files:
        raise FileNotFoundError(f"{model_dir} holds no files")
    for path in files:
        digest.update(f"{path.relative_to(model_dir).as_posix()}\0{path.stat().st_size}\0".encode())
        with path.open("rb") as fh:
            digest.update(hashlib.file_digest(fh, "sha256").digest())
    return digest.hexdigest()


def cached_export_path(model_name: str, model_dir: Path) -> Path:
    """The cache file for ``model_dir``'s export (it may not exist yet)."""
    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", model_name).strip("._") or "model"
    return cache_root() / "onnx" / f"{safe}-{_remembered_digest(model_dir)[:20]}-v{EXPORT_VERSION}.onnx"


def _remembered_digest(model_dir: Path) -> str:
    """:func:`model_digest`, remembered in the cache folder under the files' paths, sizes, mtimes and
    inodes: reading 90 MB of weights on every start costs ~0.1 s, a stat of each file nothing."""
    files = sorted(p for p in model_dir.rglob("*") if p.is_file())
    stamp = hashlib.sha256(
        json.dumps([(str(p.resolve()), p.stat().st_size, p.stat().st_mtime_ns, p.stat().st_ino) for p in files])
        .encode()
    ).hexdigest()
    memo_path = cache_root() / "onnx" / "digests.json"
    try:
        memo = json.loads(memo_path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        memo = {}
    if not isinstance(memo, dict):
        memo = {}
    if isinstance(memo.get(stamp), str):
        return memo[stamp]
    digest = model_digest(model_dir)
    memo[stamp] = digest
    with contextlib.suppress(OSError):  # best effort: a read-only cache only costs the hashing next time
        write_json(memo_path, memo, prefix=".digests-")
    return digest


class OnnxEncoder:
    """Tokenise with the stored tokenizer, run the graph, return ``sentence_embedding`` rows."""

    def __init__(self, path: Path, threads: int = 0) -> None:
        import onnxruntime as ort
        from tokenizers import Tokenizer

        options = ort.SessionOptions()
        options.log_severity_level = 3  # errors only: ORT's warnings are about its own internals
        options.intra_op_num_threads = threads  # 0: one per core
        # no busy-waiting between runs: on a small shared machine it steals the core the CLI's other
        # thread (opening the store) needs, for a per-query gain of about a millisecond
        options.add_session_config_entry("session.intra_op.allow_spinning", "0")
        self.path = Path(path)
        self.session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        raw = self.session.get_modelmeta().custom_metadata_map.get(META_KEY)
        if raw is None:
            raise ValueError(f"{path} has no {META_KEY!r} metadata: it was not exported by metamemory")
        spec: dict[str, Any] = json.loads(raw)
        if spec.get("export_version") != EXPORT_VERSION:
            raise ValueError(f"{path} is export version {spec.get('export_version')}, not {EXPORT_VERSION}")
        self.spec = spec
        self.dimension = int(spec["dimension"])
        # the graph's own inputs: the exporter drops those the model ignores
        self.inputs = [i.name for i in self.session.get_inputs()]
        if not supported_inputs(self.inputs):
            raise ValueError(f"{path} takes inputs {self.inputs}; only {sorted(_ENCODING_FIELDS)} are known")
        self.output: str = spec["output"]
        self.lowercase = bool(spec.get("do_lower_case", False))
        self.tokenizer = Tokenizer.from_str(spec["tokenizer"])
        self.tokenizer.enable_truncation(max_length=int(spec["max_seq_length"]), strategy="longest_first")
        self.tokenizer.enable_padding(**spec["padding"])

    def encode(self, texts: list[str], batch_size: int) -> np.ndarray:
        """Embeddings of ``texts`` in order; batches are formed longest-first to pad less (as in ST).

        Texts are cut to :data:`~.base.MAX_EMBED_CHARS` first: the tokenizer truncates to the model's
        length only after tokenising all of a text, which for a 50 MB caption took 70 s and 7 GB.
        """
        import numpy as np

        def run(encodings: list[Any]) -> np.ndarray:
            feed = {
                name: np.asarray([getattr(e, _ENCODING_FIELDS[name]) for e in encodings], dtype=np.int64)
                for name in self.inputs
            }
            return self.session.run([self.output], feed)[0]

        return encode_in_batches(self.tokenizer, texts, batch_size, self.dimension, self.lowercase, run)


def encode_in_batches(
    tokenizer: Any, texts: list[str], batch_size: int, dimension: int, lowercase: bool, run: Any
) -> np.ndarray:
    """``run(encodings)`` over batches of the tokenised ``texts`` (cut to MAX_EMBED_CHARS first,
    lower-cased if the model is), longest first to pad less (as sentence-transformers does); the
    rows come back in the texts' order."""
    import numpy as np

    texts = truncate_texts(texts)
    if lowercase:
        texts = [t.lower() for t in texts]
    order = sorted(range(len(texts)), key=lambda i: -len(texts[i]))
    out = np.empty((len(texts), dimension), dtype=np.float32)
    for start in range(0, len(order), max(1, batch_size)):
        idx = order[start : start + batch_size]
        out[idx] = run(tokenizer.encode_batch([texts[i] for i in idx]))
    return out


def supported_inputs(names: list[str]) -> bool:
    return bool(names) and all(n in _ENCODING_FIELDS for n in names)
