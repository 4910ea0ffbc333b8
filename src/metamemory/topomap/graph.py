"""Building the map's graph from node arrays: KD-tree neighbours, consecutive edges, and the
neighbour lists of a map grown by new nodes.

Pure functions over arrays (positions, times, recording codes, the (n, k) neighbour table); the
:class:`~metamemory.topomap.TopoMap` holds the arrays and calls these.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .base import TopoMapError, dist

# Duplicate positions would give zero-weight edges; keep them strictly positive so that a stored
# edge can never be mistaken for a missing one.
MIN_WEIGHT = 1e-9


def check_params(link_radius: float, max_neighbors: int, max_step: float | None) -> tuple[float, int, float]:
    """(link_radius, max_neighbors, max_step) checked; max_step defaults to ``5 * link_radius``."""
    if not (link_radius > 0 and math.isfinite(link_radius)):
        raise TopoMapError(f"topomap link_radius must be a positive number of metres, got {link_radius}")
    if int(max_neighbors) < 1:
        raise TopoMapError(f"topomap max_neighbors must be at least 1, got {max_neighbors}")
    step = 5.0 * link_radius if max_step is None else float(max_step)
    if not step > 0:
        raise TopoMapError(f"topomap max_step must be positive, got {max_step}")
    return float(link_radius), int(max_neighbors), step


def knn_of(tree: Any, query: np.ndarray, offset: int, radius: float, k: int) -> np.ndarray:
    """(m, k) indices of the k nearest tree points within radius of each query point
    (query point ``i`` is tree point ``offset + i`` and excluded), -1 where fewer."""
    m = query.shape[0]
    kk = min(k + 1, tree.n)
    d, j = tree.query(query, k=list(range(1, kk + 1)), distance_upper_bound=np.nextafter(radius, np.inf))
    self_idx = np.arange(offset, offset + m)[:, None]
    valid = (j < tree.n) & (j != self_idx) & (d <= radius)
    rank = np.cumsum(valid, axis=1)
    valid &= rank <= k
    out = np.full((m, k), -1, dtype=np.int32)
    r, c = np.nonzero(valid)
    out[r, rank[r, c] - 1] = j[r, c]
    return out


def top_k_per_group(
    group: np.ndarray, cand: np.ndarray, distance: np.ndarray, k: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Keep the ``k`` nearest candidates of each group; returns (group, rank, candidate)."""
    order = np.lexsort((distance, group))
    g, c = group[order], cand[order]
    if g.size == 0:
        return g, g.copy(), c
    first = np.r_[True, g[1:] != g[:-1]]
    starts = np.maximum.accumulate(np.where(first, np.arange(g.size), 0))
    rank = np.arange(g.size) - starts
    keep = rank < k
    return g[keep], rank[keep], c[keep]


def consecutive_pairs(
    xy: np.ndarray, times: np.ndarray, rec: np.ndarray, max_step: float
) -> tuple[np.ndarray, np.ndarray]:
    """Node pairs that follow each other in time within one recording, at most ``max_step`` apart."""
    order = np.lexsort((times, rec))
    a, b = order[:-1], order[1:]
    keep = (rec[a] == rec[b]) & (dist(xy[a], xy[b]) <= max_step)
    return a[keep], b[keep]


def make_graph(
    xy: np.ndarray,
    times: np.ndarray,
    rec: np.ndarray,
    knn: np.ndarray,
    max_step: float,
    posted: np.ndarray | None = None,
) -> Any:
    """The symmetric CSR adjacency matrix: radius-neighbour edges plus consecutive edges,
    each undirected edge once per direction, weighted by planar distance. ``posted`` (a mask of
    the nodes nobody walked to: segments posted to a served memory) adds :func:`bridge_pairs`."""
    n, k = knn.shape
    flat = knn.ravel()
    ok = flat >= 0
    ki = np.repeat(np.arange(n, dtype=np.int64), k)[ok]
    kj = flat[ok].astype(np.int64)
    ci, cj = consecutive_pairs(xy, times, rec, max_step)
    graph = _csr(xy, np.concatenate([ki, ci]), np.concatenate([kj, cj]))
    if posted is not None and posted.any():
        bi, bj = bridge_pairs(xy, graph, posted, max_step)
        if bi.size:
            graph = _csr(xy, np.concatenate([ki, ci, bi]), np.concatenate([kj, cj, bj]))
    return graph


#: how many nearest nodes a posted part of the map looks among for one outside it
BRIDGE_CANDIDATES = 32


def bridge_pairs(xy: np.ndarray, graph: Any, posted: np.ndarray, max_step: float) -> tuple[np.ndarray, np.ndarray]:
    """Edges that join each part of the map made only of posted nodes to the rest of it.

    A built recording is a walk: its segments are joined one to the next. A posted segment (or a
    posted batch of frames) is a sighting nobody walked to on this map, so a part of the map that
    holds only posted nodes joins the nearest node outside it by one straight edge, if that is at
    most ``max_step`` away (the longest step a walk itself may take): the way a route's own ends
    join the map. Further away, it stays apart (no route, and the answer says so). The nearest
    outside node is looked for among each node's :data:`BRIDGE_CANDIDATES` nearest.
    """
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    empty = np.zeros(0, dtype=np.int64)
    n = len(xy)
    _, labels = connected_components(graph, directed=False)
    walked = np.zeros(labels.max() + 1, dtype=bool)
    walked[labels[~posted]] = True
    idx = np.nonzero(~walked[labels])[0]
    if idx.size == 0 or idx.size == n and labels.max() == 0:
        return empty, empty
    k = min(BRIDGE_CANDIDATES, n)
    d, j = cKDTree(xy).query(xy[idx], k=k, distance_upper_bound=np.nextafter(max_step, np.inf))
    d, j = d.reshape(len(idx), k), j.reshape(len(idx), k)
    other = (j < n) & (labels[np.minimum(j, n - 1)] != labels[idx][:, None])
    d = np.where(other, d, np.inf)
    best = d.argmin(axis=1)
    rows = np.arange(len(idx))
    gap, near = d[rows, best], j[rows, best]
    # the shortest gap of each posted part
    order = np.lexsort((gap, labels[idx]))
    first = np.r_[True, labels[idx][order][1:] != labels[idx][order][:-1]]
    pick = order[first]
    pick = pick[np.isfinite(gap[pick])]
    return idx[pick].astype(np.int64), near[pick].astype(np.int64)


def _csr(xy: np.ndarray, i: np.ndarray, j: np.ndarray) -> Any:
    from scipy.sparse import csr_matrix

    n = len(xy)
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    key = np.sort(lo * n + hi)  # sort + diff: much faster than np.unique's hashing here
    if key.size:  # no edges at all (every node isolated) is a valid, empty graph
        key = key[np.r_[True, key[1:] != key[:-1]]]
    lo, hi = key // n, key % n
    w = np.maximum(dist(xy[lo], xy[hi]), MIN_WEIGHT)
    return csr_matrix(
        (np.concatenate([w, w]), (np.concatenate([lo, hi]), np.concatenate([hi, lo]))), shape=(n, n)
    )


def grown_knn(
    old_tree: Any, old_xy: np.ndarray, old_knn: np.ndarray, xy_new: np.ndarray, radius: float
) -> np.ndarray:
    """The (n0 + m, k) neighbour table after appending ``xy_new`` to the ``n0`` old nodes.

    Only the new points and the old nodes within ``radius`` of them are searched (KD-tree
    queries); the result equals :func:`knn_of` over the union (up to the order of exactly tied
    neighbour distances).
    """
    from scipy.spatial import cKDTree

    n0, k = old_knn.shape
    m = len(xy_new)
    new_tree = cKDTree(xy_new)
    bound = np.nextafter(radius, np.inf)

    # Neighbours of the new nodes over the union: the k nearest old + the k nearest new.
    kk = min(k, n0)
    d_o, j_o = old_tree.query(xy_new, k=list(range(1, kk + 1)), distance_upper_bound=bound)
    new_knn = knn_of(new_tree, xy_new, 0, radius, k)
    ok_n = new_knn >= 0
    d_n = np.where(ok_n, dist(xy_new[:, None, :], xy_new[np.maximum(new_knn, 0)]), np.inf)
    ok_o = (j_o < n0) & (d_o <= radius)
    grp = np.concatenate([np.nonzero(ok_o)[0], np.nonzero(ok_n)[0]])
    cand = np.concatenate([j_o[ok_o], new_knn[ok_n].astype(np.int64) + n0])
    distance = np.concatenate([d_o[ok_o], d_n[ok_n]])
    g, rank, c = top_k_per_group(grp, cand, distance, k)
    knn_new = np.full((m, k), -1, dtype=np.int32)
    knn_new[g, rank] = c

    # Old nodes within radius of a new node may take it among their k nearest.
    pairs = old_tree.sparse_distance_matrix(new_tree, radius, output_type="ndarray")
    knn_old = old_knn
    if pairs.size:
        affected = np.unique(pairs["i"])
        cur = knn_old[affected]
        ok = cur >= 0
        cur_d = dist(old_xy[affected][:, None, :], old_xy[np.maximum(cur, 0)])
        grp = np.concatenate([np.repeat(affected, k)[ok.ravel()], pairs["i"]])
        cand = np.concatenate([cur[ok].astype(np.int64), pairs["j"].astype(np.int64) + n0])
        distance = np.concatenate([cur_d[ok], pairs["v"]])
        g, rank, c = top_k_per_group(grp, cand, distance, k)
        knn_old = knn_old.copy()
        knn_old[affected] = -1
        knn_old[g, rank] = c
    return np.concatenate([knn_old, knn_new])


def merged_recordings(
    codes: np.ndarray, names: list[str], new_names: list[str]
) -> tuple[np.ndarray, list[str]]:
    """Recording codes of the old nodes followed by the new ones, and the sorted names they index.

    Names stay sorted like :func:`numpy.unique` sorts them in ``build``, so codes stay comparable
    across cache versions.
    """
    names = list(names)
    index = {name: i for i, name in enumerate(names)}
    for name in dict.fromkeys(new_names):
        if name not in index:
            index[name] = len(names)
            names.append(name)
    codes_new = np.fromiter((index[x] for x in new_names), dtype=np.int32, count=len(new_names))
    order = np.argsort(np.asarray(names, dtype=str), kind="stable")
    remap = np.empty(len(names), dtype=np.int32)
    remap[order] = np.arange(len(names), dtype=np.int32)
    return remap[np.concatenate([codes, codes_new])], [names[i] for i in order]
