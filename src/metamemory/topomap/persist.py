"""The map on disk: an .npz file of its arrays and graph, a fingerprint of the memories it was
built from, and the cache logic that reuses, extends or rebuilds it."""

from __future__ import annotations

import hashlib
import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..atomic import atomic_file
from ..validate import world_bound
from .base import TopoMapError, validate
from .graph import check_params

if TYPE_CHECKING:
    from .map import TopoMap

log = logging.getLogger("metamemory.topomap")

FORMAT = "metamemory-topomap-1"


def fingerprint(ids: Sequence[str], xy: np.ndarray, times: np.ndarray, rec: Sequence[str]) -> str:
    """Node count + a hash of ids, positions, times and recordings: a cache is reused only for
    exactly the same memories."""
    h = hashlib.blake2b(digest_size=16)
    h.update("\x00".join(ids).encode())
    h.update(b"\x01")
    h.update("\x00".join(rec).encode())
    h.update(np.ascontiguousarray(xy, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(times, dtype=np.float64).tobytes())
    return f"{len(ids)}:{h.hexdigest()}"


# save and load read and set the map's private arrays: this module is part of the map.


def save(tm: TopoMap, path: str | os.PathLike[str]) -> None:
    """Write the map to an .npz file (atomically: a temporary file, then a rename)."""
    g = tm.graph
    with atomic_file(path, prefix=".topomap.", suffix=".tmp") as f:
        np.savez(
            f,
            format=np.array(FORMAT),
            fingerprint=np.array(tm.fingerprint),
            ids=np.asarray(tm._ids, dtype=str),
            xy=tm._xy,
            times=tm._times,
            rec=tm._rec,
            rec_names=np.asarray(tm._rec_names, dtype=str),
            knn=tm._knn,
            params=np.array([tm.link_radius, tm.max_neighbors, tm.max_step]),
            posted=np.asarray(sorted(tm.posted), dtype=str),
            indptr=g.indptr,
            indices=g.indices,
            data=g.data,
        )


def load(cls: type[TopoMap], path: str | os.PathLike[str]) -> TopoMap:
    """Read a map written by :func:`save`."""
    import zipfile

    from scipy.sparse import csr_matrix

    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["format"]) != FORMAT:
                raise TopoMapError(f"{path}: not a {FORMAT} file (format {z['format']}); rebuild the map")
            ids = [str(x) for x in z["ids"]]
            xy, times, rec, knn = z["xy"], z["times"], z["rec"], z["knn"]
            link_radius, max_neighbors, max_step = (float(v) for v in z["params"])
            n = len(ids)
            graph = csr_matrix((z["data"], z["indices"], z["indptr"]), shape=(n, n))
            tm = cls(
                ids,
                xy,
                times,
                rec,
                [str(x) for x in z["rec_names"]],
                knn,
                link_radius,
                int(max_neighbors),
                max_step,
                graph=graph,
                posted=frozenset(str(x) for x in z["posted"]) if "posted" in z else frozenset(),
            )
            tm._fp = str(z["fingerprint"])
    except TopoMapError:
        raise
    except FileNotFoundError:
        raise TopoMapError(f"{path}: no such topological map file") from None
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise TopoMapError(f"{path}: unreadable topological map ({e}); delete it to rebuild") from e
    if xy.shape != (n, 2) or knn.shape != (n, max_neighbors) or times.shape != (n,) or rec.shape != (n,):
        raise TopoMapError(f"{path}: inconsistent topological map arrays; delete it to rebuild")
    if not _sound(tm, n):
        raise TopoMapError(f"{path}: the topological map holds non-finite or out-of-range values")
    return tm


def _sound(tm: TopoMap, n: int) -> bool:
    """Whether a loaded map's numbers are ones a built map could hold (finite positions, times and
    distances; neighbour and edge indices inside the map)."""
    g = tm.graph
    bound = world_bound()
    with np.errstate(all="ignore"):
        return bool(
            np.isfinite(tm._xy).all()
            and (np.abs(tm._xy) <= bound).all()
            and np.isfinite(tm._times).all()
            and np.isfinite(g.data).all()
            and (g.data >= 0).all()
            and (g.indices.size == 0 or (g.indices.min() >= 0 and g.indices.max() < n))
            and (tm._knn.size == 0 or (tm._knn.min() >= -1 and tm._knn.max() < n))
            and np.isfinite([tm.link_radius, tm.max_step]).all()
        )


def load_or_build(
    cls: type[TopoMap],
    cache_path: str | os.PathLike[str],
    ids: Sequence[str],
    positions: Any,
    times: Any,
    recording_ids: Sequence[str] | None,
    link_radius: float,
    max_neighbors: int,
    max_step: float | None,
    posted: Sequence[str] = (),
) -> TopoMap:
    """The cached map when it fits these memories and parameters, else one extended or rebuilt
    (see TopoMap.load_or_build); a cache built with other posted recordings gets its graph again."""
    params = check_params(link_radius, max_neighbors, max_step)
    ids_v, xy, t, rec = validate(ids, positions, times, recording_ids)
    cache_path = Path(cache_path)
    if cache_path.exists():
        try:
            cached = cls.load(cache_path)
        except TopoMapError as e:
            log.warning("%s; rebuilding the topological map", e)
            cached = None
        except Exception as e:  # a derived file never bricks a memory: whatever it holds, rebuild
            log.warning("%s: cannot use the topological map (%s); rebuilding it", cache_path, e)
            cached = None
        if cached is not None and (cached.link_radius, cached.max_neighbors, cached.max_step) == params:
            regraphed = cached.posted != frozenset(posted)
            if regraphed:
                cached.posted = frozenset(posted)
                cached._graph = cached._make_graph()
            m = cached.n
            if m == len(ids_v) and cached.fingerprint == fingerprint(ids_v, xy, t, rec):
                if regraphed:
                    save_quietly(cached, cache_path)
                return cached
            if m < len(ids_v) and cached.fingerprint == fingerprint(ids_v[:m], xy[:m], t[:m], rec[:m]):
                cached.add(ids_v[m:], xy[m:], t[m:], rec[m:])
                save_quietly(cached, cache_path)
                return cached
    tm = cls.build(ids_v, xy, t, rec, *params, posted=posted)
    save_quietly(tm, cache_path)
    return tm


def save_quietly(tm: TopoMap, path: Path) -> None:
    # A cache that cannot be written costs a rebuild next time, not this query.
    try:
        tm.save(path)
    except OSError as e:
        log.warning("cannot write the topological map cache %s (%s); continuing without it", path, e)
