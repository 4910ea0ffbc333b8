"""Look-ups for whoever writes robustness questions by hand: what a simulated world holds and which
answers are unambiguous there. It prints facts; it writes no questions.

    python benchmarks/robustness/author_tools.py WORLD_DIR rooms
    python benchmarks/robustness/author_tools.py WORLD_DIR objects [--kind sofa] [--room Library]
    python benchmarks/robustness/author_tools.py WORLD_DIR unique
    python benchmarks/robustness/author_tools.py WORLD_DIR near 12.3,-4 "trash bin"
    python benchmarks/robustness/author_tools.py WORLD_DIR near Cafeteria bench
    python benchmarks/robustness/author_tools.py WORLD_DIR route Gym Library "water dispenser"
    python benchmarks/robustness/author_tools.py WORLD_DIR direction Library west bench
    python benchmarks/robustness/author_tools.py WORLD_DIR room Library
    python benchmarks/robustness/author_tools.py WORLD_DIR holding "red sofa" locker "potted plant"
    python benchmarks/robustness/author_tools.py WORLD_DIR serve bench sofa
    python benchmarks/robustness/author_tools.py WORLD_DIR scan-near bench      # rooms with a clear nearest
    python benchmarks/robustness/author_tools.py WORLD_DIR scan-route bench     # room pairs with a clear one
    python benchmarks/robustness/author_tools.py WORLD_DIR absent piano "purple sofa"  # nothing is one?
    python benchmarks/robustness/author_tools.py WORLDS_DIR check [SUITE]       # every truth of the suite
    python benchmarks/robustness/author_tools.py WORLDS_DIR check benchmarks/robustness/test.json

A place is a room name, an object id, ``sign:TEXT`` or a point ``X,Y``. An item is a kind,
optionally preceded by a colour ("red sofa"). Rankings say CLEAR when the winner wins by the
margins :mod:`metamemory.eval.truth_checks` checks (the question generator's own), so a question
written from it has a single right answer. ``seen`` counts the tour frames that show an object:
one never seen cannot be found from the memory. ``absent`` says, per item, whether the world holds
nothing that is (or reads as) it, as an ``absent`` truth's check does. ``check`` takes the folder
holding one folder per world (``medium-4/world.json`` ...) and reports every truth that fails, not
just the first; SUITE is ``suite.json`` (the dev half) unless given (``test.json``: the test half).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

from metamemory.errors import MetamemoryError
from metamemory.eval.handwritten import load_suite, ref_points, suite_cases
from metamemory.eval.truth_checks import (
    absent_violations,
    by_detour,
    by_distance,
    matching,
    nearest_margin_ok,
    on_side,
    rooms_holding,
    route_margin_ok,
    split_item,
)
from metamemory.sim.world import load_world

DEFAULT_SUITE = Path(__file__).resolve().parent / "suite.json"


class World:
    def __init__(self, world_dir: Path) -> None:
        self.data = load_world(world_dir / "world.json")
        self.points = ref_points(self.data)
        self.rooms = {r["name"]: r for r in self.data["rooms"]}
        self.objects = {o["id"]: o for o in self.data["objects"]}
        self.seen: Counter[str] = Counter()
        vis = world_dir / "visibility.jsonl"
        if vis.exists():
            for line in vis.read_text().splitlines():
                for v in json.loads(line)["visible"]:
                    self.seen[v["id"]] += 1

    def point(self, place: str) -> tuple[float, float]:
        if place in self.points:
            return self.points[place]
        try:
            x, y = (float(v) for v in place.split(","))
        except ValueError:
            raise SystemExit(f"no room, object id, sign:TEXT or X,Y called {place!r}") from None
        return (x, y)

    def of(self, item: str) -> list[dict[str, Any]]:
        found = matching(self.data, item)
        if not found:
            raise SystemExit(f"no object is a {item!r}; see the `objects` command")
        return found

    def describe(self, o: dict[str, Any]) -> str:
        text = f" '{o['text']}'" if o.get("text") else ""
        return (
            f"{o['id']:22s} {o['color']:7s} {o['kind']:18s} ({o['x']:7.2f}, {o['y']:7.2f}) "
            f"in {o['room']:26s} seen {self.seen[o['id']]}{text}"
        )


def show(w: World, scored: list, ok: bool, label: str = "d") -> None:
    for d, o in scored[:5]:
        print(f"  {label}={d:6.2f}  {w.describe(o)}")
    print("  ->", "CLEAR" if ok else "AMBIGUOUS")


def check(worlds_dir: Path, suite_path: Path) -> int:
    suite = load_suite(suite_path)
    failures = 0
    for name in sorted(suite.worlds):
        world = load_world(worlds_dir / name / "world.json")
        for q in suite.questions:
            if q.world != name:
                continue
            one = type(suite)(suite.worlds, [q])
            try:
                suite_cases(one, name, world)
            except MetamemoryError as err:
                failures += 1
                print(f"FAIL {q.id}: {err}")
    print(
        f"{len(suite.questions)} questions, {failures} failing; kinds: {dict(sorted(suite.kinds().items()))}"
    )
    return 1 if failures else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("world", type=Path, help="a world folder holding world.json (check: the folder of worlds)")
    p.add_argument(
        "command",
        choices=[
            "rooms",
            "objects",
            "unique",
            "near",
            "route",
            "direction",
            "room",
            "holding",
            "serve",
            "scan-near",
            "scan-route",
            "absent",
            "check",
        ],
    )
    p.add_argument("args", nargs="*")
    p.add_argument("--kind")
    p.add_argument("--room")
    a = p.parse_args()
    cmd, args = a.command, a.args
    if cmd == "check":
        return check(a.world, Path(args[0]) if args else DEFAULT_SUITE)
    w = World(a.world)
    if cmd == "rooms":
        for name, r in w.rooms.items():
            cx, cy = w.points[name]
            n = sum(o["room"] == name for o in w.objects.values())
            print(f"{name:28s} {r['type']:16s} centroid ({cx:7.2f}, {cy:7.2f})  {n} objects")
    elif cmd == "objects":
        for o in w.objects.values():
            if (a.kind is None or o["kind"] == a.kind) and (a.room is None or o["room"] == a.room):
                print(w.describe(o))
    elif cmd == "unique":
        kinds = Counter(o["kind"] for o in w.objects.values())
        pairs = Counter((o["kind"], o["color"]) for o in w.objects.values())
        for o in sorted(w.objects.values(), key=lambda o: (o["kind"], o["color"])):
            unique_kind, unique_pair = kinds[o["kind"]] == 1, pairs[(o["kind"], o["color"])] == 1
            if unique_kind or unique_pair:
                print(f"{'KIND-UNIQUE' if unique_kind else 'COLOUR-UNIQUE':14s} {w.describe(o)}")
    elif cmd == "near":
        scored = by_distance(w.point(args[0]), w.of(args[1]))
        show(w, scored, nearest_margin_ok(scored))
    elif cmd == "route":
        pa, pb = w.point(args[0]), w.point(args[1])
        scored = by_detour(pa, pb, w.of(args[2]))
        print(f"  |AB| = {math.dist(pa, pb):.1f} m")
        show(w, scored, route_margin_ok(scored, math.dist(pa, pb)), "detour")
    elif cmd == "direction":
        scored, in_cone = on_side(w.point(args[0]), args[1], w.of(args[2]))
        show(w, scored, in_cone and nearest_margin_ok(scored))
    elif cmd == "room":
        inside = [o for o in w.objects.values() if o["room"] == args[0]]
        for o in inside:
            print(w.describe(o))
        items = sorted({o["kind"] for o in inside} | {f"{o['color']} {o['kind']}" for o in inside})
        print("  item triples held by no other room:")
        for combo in itertools.combinations(items, 3):
            if len({split_item(c)[1] for c in combo}) == 3 and rooms_holding(w.data, list(combo)) == {
                args[0]
            }:
                print("   ", " + ".join(combo))
    elif cmd == "holding":
        print("  rooms holding all of them:", sorted(rooms_holding(w.data, args)) or "none")
    elif cmd == "serve":
        print(json.dumps([o["id"] for item in args for o in w.of(item)]))
    elif cmd == "absent":
        for item in args:
            found = absent_violations(w.data, item)
            print(f"  {item!r}: " + ("ABSENT" if not found else "PRESENT: " + "; ".join(found[:6])))
    elif cmd == "scan-near":
        for name in w.rooms:
            scored = by_distance(w.points[name], w.of(args[0]))
            if nearest_margin_ok(scored):
                second = f"{scored[1][0]:.1f}" if len(scored) > 1 else "-"
                o = scored[0][1]
                print(
                    f"  from {name:24s} -> {o['id']:20s} in {o['room']:24s} d {scored[0][0]:5.1f} (next {second})"
                )
    elif cmd == "scan-route":
        for a_name, b_name in itertools.combinations(w.rooms, 2):
            pa, pb = w.points[a_name], w.points[b_name]
            scored = by_detour(pa, pb, w.of(args[0]))
            if math.dist(pa, pb) >= 20 and route_margin_ok(scored, math.dist(pa, pb)):
                o, second = scored[0][1], f"{scored[1][0]:.1f}" if len(scored) > 1 else "-"
                print(
                    f"  {a_name} -> {b_name} (|AB| {math.dist(pa, pb):.0f}): {o['id']} in {o['room']} "
                    f"detour {scored[0][0]:.1f} (next {second})"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
