"""The map's bounded shortest paths: searched over the region a source and its targets span, yet
the same distances as Dijkstra over the whole graph, for every target, detours included."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

from metamemory.topomap import TopoMap, search
from metamemory.topomap.search import bounded_search, widening_search


@pytest.fixture(autouse=True)
def bounded_even_when_small(monkeypatch):
    """These maps are small: search them by region all the same."""
    monkeypatch.setattr(search, "WHOLE_GRAPH_NODES", 0)


def _map(seed: int) -> TopoMap:
    """Two random walks (two components) in a 300 m square; the first bends around a 25 m wall at
    x = 150 that it crosses only near y = 290, so straight lines across it are far too short."""
    rng = np.random.default_rng(seed)
    walks = []
    for offset, n in ((0.0, 3000), (1000.0, 600)):
        heading = np.cumsum(rng.normal(0, 0.3, size=n))
        xy = np.cumsum(2.0 * np.stack([np.cos(heading), np.sin(heading)], axis=1), axis=0)
        xy = np.abs((xy + 300.0) % 600.0 - 300.0)  # reflected into [0, 300]
        walls = (np.abs(xy[:, 0] - 150.0) < 12.5) & (xy[:, 1] < 280.0)
        walks.append(xy[~walls] + offset)
    # a corridor along the top, so the two halves of the first walk join only there
    corridor = np.column_stack([np.linspace(0, 300, 200), np.full(200, 292.0)])
    xy = np.concatenate([walks[0], corridor, walks[1]])
    recs = ["a"] * len(walks[0]) + ["c"] * len(corridor) + ["b"] * len(walks[1])
    return TopoMap.build([f"n{i}" for i in range(len(xy))], xy, np.arange(len(xy), dtype=float), recs)


@pytest.mark.parametrize("seed", [0, 1])
def test_bounded_distances_equal_the_whole_graph_ones(seed):
    tm = _map(seed)
    rng = np.random.default_rng(100 + seed)
    labels = tm.components()
    full = {}
    smaller = 0
    for _ in range(12):
        source = int(rng.integers(0, tm.n))
        # near targets, far ones, ones behind the wall, ones in the other component
        near = np.flatnonzero(np.hypot(*(tm._xy - tm._xy[source]).T) < 40.0)
        targets = np.unique(np.concatenate([rng.choice(near, size=min(5, len(near))), rng.integers(0, tm.n, 6)]))
        dist, _ = widening_search(
            tm.graph, labels, tm._xy, tm._get_grid(), tm.link_radius, np.array([source]), targets
        )
        if source not in full:
            full[source] = dijkstra(tm.graph, directed=True, indices=source)
        assert np.array_equal(dist[0, targets], full[source][targets])
        nodes, _, _ = bounded_search(tm.graph, tm._xy, tm._get_grid(), tm.link_radius, source, near[:5])
        smaller += len(nodes) < tm.n // 4
    assert smaller >= 6  # local questions search a small part of the map


def test_routes_and_route_features_equal_the_whole_graph_ones():
    tm = _map(3)
    rng = np.random.default_rng(5)
    xy = tm._xy
    for _ in range(6):
        s, e = xy[rng.integers(0, tm.n, 2)]
        cands = xy[rng.integers(0, tm.n, 8)] + rng.normal(0, 1.0, (8, 2))
        feats = tm.route_features([tuple(s)], [tuple(e)], [tuple(c) for c in cands])
        s_node, e_node = tm.nearest_node(*s), tm.nearest_node(*e)
        from_s = dijkstra(tm.graph, directed=True, indices=s_node)
        from_e = dijkstra(tm.graph, directed=True, indices=e_node)
        s_leg = float(np.hypot(*(s - xy[s_node])))
        e_leg = float(np.hypot(*(e - xy[e_node])))
        route = tm.shortest_path(tuple(s), tuple(e))
        if np.isfinite(from_s[e_node]):
            assert route is not None and route.length == s_leg + from_s[e_node] + e_leg
        else:
            assert route is None
        for c, f in zip(cands, feats, strict=True):
            c_node = tm.nearest_node(*c)
            c_leg = float(np.hypot(*(c - xy[c_node])))
            want = s_leg + from_s[c_node] + c_leg
            assert f["distance_from_start"] == (want if np.isfinite(want) else None)
            if route is not None and np.isfinite(want):
                detour = want + (e_leg + from_e[c_node] + c_leg) - route.length
                assert f["detour"] == max(detour, 0.0)


def test_a_target_behind_the_wall_widens_the_region_until_its_distance_is_exact():
    tm = _map(0)
    source, target = tm.nearest_node(135.0, 100.0), tm.nearest_node(165.0, 100.0)
    straight = float(np.hypot(*(tm._xy[source] - tm._xy[target])))
    nodes, d, _ = bounded_search(tm.graph, tm._xy, tm._get_grid(), tm.link_radius, source, np.array([target]))
    exact = dijkstra(tm.graph, directed=True, indices=source)[target]
    assert exact > 5 * straight  # round the wall: the first bound (1.5 x straight) was too short
    assert d[np.searchsorted(nodes, target)] == exact
