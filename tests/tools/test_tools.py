from __future__ import annotations

import math

import numpy as np
import pytest

from metamemory.backends.registry import resolve
from metamemory.tools.base import ToolError
from metamemory.tools.context import ToolContext
from metamemory.tools.mi import memory_integration, mi_tool
from metamemory.tools.srr import range_retrieval, srr_tool
from metamemory.tools.ssr import semantic_retrieval, ssr_tool
from recording_fixtures import hand_layout


@pytest.fixture
def ctx(hand_memory):
    return ToolContext(hand_memory, vlm=resolve("vlm", "fake"))


def test_ssr_ranks_by_similarity_and_verifies_against_the_image_check(ctx):
    result = semantic_retrieval(ctx, "red vending machine", k=5)
    top = result.candidates[0]
    assert top.position == (10.0, 0.0)
    assert top.verified is True and top.check.source == "caption"  # the hand memory has no tiles
    assert "verified: red vending machine" in top.check.refined_caption
    sims = [c.similarity for c in result.candidates]
    assert sims == sorted(sims, reverse=True)
    # other vending machines are retrieved but fail the check for "red"
    assert any(c.verified is False and "vending machine" in c.caption for c in result.candidates)
    # the LLM sees the same candidates, serialised
    seen = result.to_json()["candidates"][0]
    assert seen["id"] == top.id and seen["verified"] is True and seen["verified_by"] == "caption"


def test_ssr_without_a_vlm_checks_the_captions(hand_memory):
    result = semantic_retrieval(ToolContext(hand_memory), "refrigerator", k=3)
    fridges = [c for c in result.candidates if "refrigerator" in c.caption]
    assert fridges and all(c.verified is True and c.check.checker == "caption-match" for c in fridges)
    assert all(c.verified is False for c in result.candidates if "refrigerator" not in c.caption)


def test_ssr_respects_the_time_window(hand_memory):
    ctx = ToolContext(hand_memory, time_window=(1000.0, 1000.0 + 3 * 10))  # only the first 11 memories
    xs = [c.x for c in semantic_retrieval(ctx, "vending machine", k=20).candidates]
    assert xs and max(xs) <= 20.0


def test_ssr_rejects_bad_arguments(ctx):
    with pytest.raises(ToolError):
        semantic_retrieval(ctx, "  ")
    with pytest.raises(ToolError):
        ssr_tool(ctx).run(k=3)  # target missing


@pytest.mark.parametrize(
    "call,field",
    [
        (lambda ctx: semantic_retrieval(ctx, "bin", k=0), "k"),
        (lambda ctx: semantic_retrieval(ctx, "bin", k=51), "k"),
        (lambda ctx: range_retrieval(ctx, 0, 0, 5, "bin", k=-3), "k"),
        (lambda ctx: range_retrieval(ctx, 0, 0, 0, "bin"), "radius"),
        (lambda ctx: range_retrieval(ctx, float("nan"), 0, 5, "bin"), "x"),
        (lambda ctx: memory_integration(ctx, "q", starts=[], candidates=MACHINES), "starts"),
    ],
)
def test_tool_arguments_are_held_to_their_schema_bounds_for_every_caller(ctx, call, field):
    # a planner calling the function directly gets the same check as an LLM calling the tool
    with pytest.raises(ToolError) as info:
        call(ctx)
    assert field in str(info.value)


@pytest.mark.parametrize("centre,radius", [((50.0, 0.0), 9.0), ((100.0, 10.0), 4.0), ((0.0, 0.0), 2.0)])
def test_srr_returns_exactly_the_memories_in_the_radius(ctx, centre, radius):
    result = range_retrieval(ctx, centre[0], centre[1], radius, "corridor", k=50)
    got = sorted(c.position for c in result.candidates)
    expected = sorted((x, y) for x, y, _ in hand_layout() if math.dist((x, y), centre) <= radius + 1e-9)
    assert got == expected
    assert result.in_range == len(expected)
    assert all(c.distance <= radius + 1e-9 for c in result.candidates)


def test_srr_ranks_in_range_memories_by_caption_and_keeps_k(ctx):
    result = range_retrieval(ctx, 41.0, 0.0, 6.0, "microwave", k=2)
    assert len(result.candidates) == 2 and result.in_range > 2
    assert result.candidates[0].caption.startswith("a microwave")
    assert result.candidates[0].verified is True


def test_srr_uses_the_llm_ranking_when_given(hand_memory):
    from metamemory.backends.base import ChatReply

    in_range = hand_memory.store.within(41.0, 0.0, 6.0)
    fridge = next(r.id for r in in_range if "refrigerator" in r.caption)
    llm = resolve("llm", "fake", replies=[ChatReply(content=f'{{"ids": ["{fridge}"]}}')])
    result = range_retrieval(ToolContext(hand_memory, llm=llm), 41.0, 0.0, 6.0, "cold storage", k=1)
    assert result.ranking == "llm"
    assert result.candidates[0].id == fridge


def test_srr_rejects_a_non_positive_radius(ctx):
    with pytest.raises(ToolError):
        srr_tool(ctx).run(x=0, y=0, radius=-1, target="x")


MACHINES = [{"x": 10.0, "y": 0.0}, {"x": 60.0, "y": 0.0}, {"x": 100.0, "y": 30.0}, {"x": 50.0, "y": -40.0}]


def test_mi_route_features_and_choice_for_a_route_question(ctx):
    ctx.vlm = None  # read by rule
    result = memory_integration(
        ctx,
        "vending machine on the route from the gym to the library",
        starts=[{"x": 0, "y": 0}],
        ends=[{"x": 100, "y": 50}],
        candidates=MACHINES,
    )
    by_label = {c.label: c for c in result.candidates}
    # the dead end costs 40 m there and back (a little less where 4 m links cut the corner)
    assert 75.0 <= by_label["C4"].features["detour"] <= 80.0
    assert by_label["C2"].features["detour"] == pytest.approx(0.0, abs=0.5)
    # C1, C2 and C3 lie on the route; the rule takes one with no detour and says it chose by rule
    assert result.choice.label in ("C1", "C2", "C3") and result.choice.by == "rules"
    assert by_label[result.choice.label].features["detour"] == pytest.approx(0.0, abs=0.5)
    assert 146.0 <= result.routes[0].length <= 150.0
    assert ctx.maps, "a cognitive map was drawn"


def test_mi_nearest_by_walking_distance(ctx):
    ctx.vlm = None
    result = memory_integration(
        ctx, "nearest vending machine", starts=[{"x": 55, "y": 0}], candidates=MACHINES
    )
    assert (result.choice.x, result.choice.y) == (60.0, 0.0)


def test_mi_direction_constraint(ctx):
    ctx.vlm = None
    result = memory_integration(
        ctx,
        "nearest vending machine west of here",
        starts=[{"x": 55, "y": 0}],
        candidates=MACHINES,
        direction="west",
    )
    assert (result.choice.x, result.choice.y) == (10.0, 0.0)


def test_mi_asks_the_vlm_to_read_the_map(ctx):
    ctx.vlm = resolve("vlm", "fake", choose=lambda question, cands: cands[-1]["label"])
    result = mi_tool(ctx).run(question="q", starts=[{"x": 0, "y": 0}], candidates=MACHINES)
    assert result.choice.label == "C4" and result.choice.by == "vlm"
    task, args = ctx.vlm.calls[-1]
    assert task == "read_map" and args["image"].size[0] > 100


def test_mi_rejects_malformed_points(ctx):
    with pytest.raises(ToolError):
        memory_integration(ctx, "q", starts=[{"x": "a"}], candidates=MACHINES)
    with pytest.raises(ToolError):
        memory_integration(ctx, "q", starts=[{"x": 0, "y": 0}], candidates=[])


def test_tool_schemas_are_openai_functions(ctx):
    for tool in (ssr_tool(ctx), srr_tool(ctx), mi_tool(ctx)):
        schema = tool.openai_schema()
        assert schema["type"] == "function"
        params = schema["function"]["parameters"]
        assert params["type"] == "object" and set(params["required"]) <= set(params["properties"])
        assert np.all([isinstance(v, dict) for v in params["properties"].values()])
