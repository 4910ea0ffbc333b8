"""A place only its sign names is located where the views around the sign that the VLM places in
it were taken, not where the sign was read (hand-made candidates; the planner's tools stubbed)."""

from __future__ import annotations

from metamemory.agent.planner import RulePlanner
from metamemory.tools.results import Candidate, Check
from metamemory.trace import Trace


def _seen(id_: str, x: float, y: float, caption: str) -> Candidate:
    return Candidate(id_, x, y, 0.0, caption, check=Check(True, "image", "vlm"))


class _Stubbed(RulePlanner):
    def __init__(self, ssr: list[Candidate], srr: list[Candidate]) -> None:
        self.trace = Trace("q")
        self._ssr, self._srr, self.asked = ssr, srr, []

    def ssr(self, target, k=None):  # type: ignore[override]
        return self._ssr

    def srr(self, x, y, radius, target, k=None):  # type: ignore[override]
        self.asked.append((x, y, target))
        return self._srr

    def relevance(self, candidates, queries, expansions=None):  # type: ignore[override]
        return [1.0 for _ in candidates]


def test_a_place_named_only_by_its_sign_is_where_the_vlm_places_views_near_it() -> None:
    sign = _seen("s", 0.0, 0.0, "A corridor. A sign reads 'Lab 12'.")
    inside = [_seen("a", 10.0, 0.0, "A lab."), _seen("b", 12.0, 2.0, "A lab.")]
    planner = _Stubbed([sign], inside)
    place = planner.locate("Lab 12")
    assert planner.asked == [(0.0, 0.0, "Lab 12")]
    assert place is not None and place.x > 5.0  # moved from the sign into the room


def test_a_place_its_captions_name_as_where_the_camera_is_needs_no_search_around() -> None:
    there = _seen("t", 3.0, 4.0, "Inside the Lab 12, a bench is visible.")
    planner = _Stubbed([there], [_seen("far", 9.0, 9.0, "A lab.")])
    place = planner.locate("Lab 12")
    assert planner.asked == [] and place is not None and place.position == (3.0, 4.0)
