"""Understanding a question nobody here wrote: one hand-made example per feature.

The target comes from the sentence's structure (a verb before its object is no thing), a colour
given after the thing is the thing's, the target is grounded in what the memory's captions say,
the question is parsed once per ask, and a question about something the memory never saw is
answered "not seen" with the nearest miss.
"""

from __future__ import annotations

import json

import pytest

from metamemory.agent import ask as ask_module
from metamemory.agent import localizing, planner
from metamemory.agent.ask import answer_question
from metamemory.agent.planner import RulePlanner
from metamemory.backends.registry import resolve
from metamemory.cli import main
from metamemory.language.parse import parse_question
from metamemory.language.parse.structure import loose_colour, structural_targets
from metamemory.tools.context import ToolContext
from metamemory.trace import Trace
from metamemory.types import NOT_SEEN


@pytest.mark.parametrize(
    "question,target",
    [
        ("Might you spot the sofa for me?", "sofa"),  # a verb before its object
        ("Could you point out the bin, please?", "bin"),  # a verb, its particle, its object
        ("Kindly fetch me the location of the green locker.", "green locker"),  # "location of X" names X
        ("Do you recall seeing a blue backpack?", "blue backpack"),  # a verb after a subject
        ("Guide me over to the bench, would you?", "bench"),  # a verb, its object pronoun, a preposition
        ("I am hunting for a stapler, got a clue?", "stapler"),
    ],
)
def test_a_word_of_the_request_never_becomes_the_target(question: str, target: str) -> None:
    assert parse_question(question).target == target


def test_structural_targets_leave_out_people_time_and_talk() -> None:
    assert structural_targets("Could my friend and I find a bench in ten minutes, any idea?") == ["bench"]
    assert structural_targets("Where is Room 224?") == ["Room 224"]  # a named place is a thing


@pytest.mark.parametrize(
    "question,target",
    [
        ("Where can one locate the sofa, the grey one?", "grey sofa"),  # an apposition
        ("Where's the chair that is red?", "red chair"),  # a relative clause
        ("Point out the bin in blue.", "blue bin"),  # "in blue"
        ("Where is the red chair?", "red chair"),  # before the noun, as always
    ],
)
def test_a_colour_attaches_to_its_noun_in_any_position(question: str, target: str) -> None:
    assert parse_question(question).target == target


def test_a_colour_of_another_thing_is_not_the_targets() -> None:
    assert loose_colour("where is the chair by the blue bin", "chair") is None
    assert loose_colour("the red or the blue one", "chair") is None  # two colours: which one?
    q = parse_question("Is there a chair next to the blue bin?")
    assert q.target == "chair" and q.landmark == "blue bin"


def _ask(memory, question, **kw):
    return answer_question(memory, question, vlm=resolve("vlm", "fake"), map_reader="rules", **kw)


def test_a_thing_the_memory_never_saw_is_not_seen(hand_memory) -> None:
    answer = _ask(hand_memory, "Where is the harp?")
    assert answer.position is None and answer.refused and answer.reason == NOT_SEEN
    assert answer.reasoning.startswith("I saw no harp; the closest thing I saw was")
    assert answer.evidence  # the nearest miss
    data = answer.to_json()
    assert data["answer"] is None and data["reason"] == NOT_SEEN and data["not_seen"] is True
    assert not answer.route


def test_a_caption_that_clearly_matches_is_not_refused(hand_memory) -> None:
    answer = _ask(hand_memory, "Could you point me at the microwave?")
    assert answer.position == (42.0, 0.0) and not answer.refused


def test_a_lone_image_yes_is_no_support(hand_memory) -> None:
    """A VLM that slips once (yes to one image, its rewrite naming the harp) does not make a harp
    seen; two looks side by side that both find it do."""
    from metamemory.agent.scoring import supports
    from metamemory.tools.results import Candidate, Check

    def looked(i: int, x: float, present: bool) -> Candidate:
        check = Check(present, "image", "vlm", refined_caption="a harp" if present else "a corridor")
        return Candidate(f"m{i}", x, 0.0, 0.0, "a grey corridor", check=check, recording="r")

    lone = [looked(0, 0.0, True), looked(1, 30.0, False)]
    assert supports(lone, [0.1, 0.1], [1.0, 0.0]) == [0.1, 0.0]
    pair = [looked(0, 0.0, True), looked(1, 2.0, True)]
    assert supports(pair, [0.1, 0.1], [1.0, 1.0]) == [1.0, 1.0]
    rejected = [looked(0, 0.0, False)]
    assert supports(rejected, [0.7], [0.0]) == [0.0]  # looked at, not there: its caption misled

    slip = resolve("vlm", "fake", present=lambda record, target: target == "harp" and record.x == 20.0)
    answer = answer_question(hand_memory, "Where is the harp?", vlm=slip, map_reader="rules")
    assert answer.refused


def test_an_unsupported_target_falls_back_to_a_thing_another_sentence_names(hand_memory) -> None:
    from dataclasses import replace

    ctx = ToolContext(hand_memory, vlm=resolve("vlm", "fake"), map_reader="rules")
    parsed = parse_question("Where is the harp?")
    assert RulePlanner(ctx, Trace("q")).run(parsed).position is None  # nothing supports a harp
    told = replace(parsed, mentions=["microwave"])  # "My friend said 'by the microwave'. ..."
    plan = RulePlanner(ctx, Trace("q")).run(told)
    assert plan.position == (42.0, 0.0)


def test_the_planner_can_be_told_not_to_refuse(hand_memory) -> None:
    ctx = ToolContext(hand_memory, vlm=resolve("vlm", "fake"), map_reader="rules")
    plan = RulePlanner(ctx, Trace("q"), refuse=False).run("Where is the harp?")
    assert plan.position is not None


def test_the_target_is_grounded_in_the_memory_vocabulary(hand_memory) -> None:
    """Of the things a sentence names, the one the captions speak about is asked for."""
    ctx = ToolContext(hand_memory, vlm=resolve("vlm", "fake"), map_reader="rules")
    rules = RulePlanner(ctx, Trace("q"))
    parsed = parse_question("Where is the gizmo microwave thing?")
    from dataclasses import replace

    asked = replace(parsed, target="gizmo", query="gizmo", phrases=["gizmo", "microwave"])
    assert rules.ground(asked).target == "microwave"
    kept = replace(parsed, target="refrigerator", query="refrigerator", phrases=["refrigerator", "microwave"])
    assert rules.ground(kept).target == "refrigerator"  # the captions use it: it stays
    unknown = replace(parsed, target="harp", query="harp", phrases=["harp", "lyre"])
    assert rules.ground(unknown).target == "harp"  # nothing better: the memory will refuse it


def test_a_position_question_is_parsed_once_per_ask(hand_memory, monkeypatch) -> None:
    calls: list[str] = []
    real = parse_question

    def counting(text: str):
        calls.append(text)
        return real(text)

    for module in (ask_module, planner, localizing):
        monkeypatch.setattr(module, "parse_question", counting)
    answer = _ask(hand_memory, "I am at 100, 50. Where is the nearest vending machine?")
    assert answer.position is not None and answer.route_start.source == "question"
    assert len(calls) == 1


@pytest.mark.parametrize(
    "question,kind",
    [
        ("When did I last see the vending machine?", "time"),
        ("How long was I near the vending machine?", "duration"),
        ("Did I see a vending machine?", "binary"),
        ("Did you stop at the vending machine?", "binary"),
    ],
)
def test_every_kind_of_question_is_parsed_once_per_ask(hand_memory, monkeypatch, question, kind) -> None:
    from metamemory.language.parse import question as question_module

    calls: list[str] = []
    real = question_module.time_and_body

    def counting(text: str):
        calls.append(text)
        return real(text)

    monkeypatch.setattr(question_module, "time_and_body", counting)  # every parse passes here
    answer = _ask(hand_memory, question)
    assert answer.kind == kind
    assert calls == [question]


def test_the_parse_holds_what_the_question_says_about_time() -> None:
    time = parse_question("You started moving at 2026-12-15 09:00:00. When did I leave the Library this morning?").time
    assert time.stated.started is not None and [p.words for p in time.phrases.phrases] == ["this morning"]
    assert time.event is not None and time.event.thing == "Library" and time.boundary == "end"
    since = parse_question("Since when have I been in the lounge?").time
    assert since.since_when and since.perfect and since.boundary == "start"
    assert parse_question("Did you stop in front of the red door?").time.stop.place == "red door"
    assert parse_question("Are you in the Gym?").time.present
    first = parse_question("When was the first time I saw the bench?")
    assert first.time.order == "first" and first.target == "bench"
    # a position question is narrowed by its asking sentence only, and reads without the phrase
    where = parse_question("Where was the red toolbox this morning?")
    assert where.time.phrases.windowed and where.target == "red toolbox"
    context = parse_question("I have a meeting at 3 pm. Where is the printer?")
    assert not context.time.phrases.windowed
    assert json.dumps(where.to_json())  # the trace writes it


def test_cli_ask_exits_0_on_not_seen(tmp_path, capsys) -> None:
    from recording_fixtures import write_corridor_captions

    captions_file = write_corridor_captions(tmp_path / "captions.json")
    mem = tmp_path / "mem"
    assert main(["build", str(captions_file), "--memory", str(mem), "--embedder", "fake:hash-64"]) == 0
    capsys.readouterr()
    assert main(["ask", "Where is the harp?", "--memory", str(mem), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["answer"] is None and data["not_seen"] is True
    assert main(["ask", "Where is the harp?", "--memory", str(mem)]) == 0
    assert capsys.readouterr().out.startswith("not seen  I saw no harp")


def test_the_question_is_one_typed_value_with_spans() -> None:
    from metamemory.language.parse import Kind
    from metamemory.language.parse.question import Category, Intent

    text = "I'm at 12, -4. Where is the nearest red chair next to the Library?"
    q = parse_question(text)
    assert q.kind is Kind.POSITION and q.intent is Intent.NEAR_LANDMARK and q.category is Category.GLOBAL
    for name, words in (("target", "red chair"), ("landmark", "Library"), ("at", "12, -4")):
        start, end = q.spans[name]
        assert q.normalised[start:end] == words
    with pytest.raises(AttributeError):
        q.target = "sofa"  # type: ignore[misc]  # frozen: nothing downstream rewrites the parse
    assert json.loads(json.dumps(q.to_json()))["intent"] == "near_landmark"


@pytest.mark.parametrize(
    "question,things",
    [
        ("Name the room that has a sofa, a locker and a desk.", ["sofa", "locker", "desk"]),
        ("Tell me which room features a microwave, a fridge and a sink.", ["microwave", "fridge", "sink"]),
        ("I need the spot with a red chair, a blue bin and a bookshelf.", ["red chair", "blue bin", "bookshelf"]),
    ],
)
def test_a_place_with_several_things_is_asked_for_wherever_it_stands(question: str, things: list[str]) -> None:
    q = parse_question(question)
    assert q.intent == "which_place" and q.things == things


def test_a_place_in_a_context_sentence_or_with_one_thing_is_no_place_question() -> None:
    assert parse_question("I'm in the room with the sofa and the lamp. Where is the printer?").target == "printer"
    assert parse_question("Where is the room with the printer?").things == []


def test_an_event_in_a_relative_clause_is_an_event_and_a_placing_verb_names_its_thing() -> None:
    q = parse_question("Can you go back to the position where you made the first turn")
    assert q.target_kind == "event" and q.target == "made the first turn"  # never refused: no thing to see
    assert parse_question("Take me back to the spot where I left my bag.").target == "bag"
    assert parse_question("From where I am (x=5, y=7), what's the nearest printer?").target == "printer"


def test_a_dash_ends_a_route_clause_and_a_participle_is_no_target() -> None:
    q = parse_question("Heading from Room 221 over to the Basketball Court -- any trash bin I'd pass?")
    assert (q.target, q.start, q.end) == ("trash bin", "Room 221", "Basketball Court")


def test_a_place_named_by_what_it_is_for_is_a_need() -> None:
    q = parse_question("Where's a charging spot around here?")
    assert q.target_kind == "need" and q.need == "charging" and "charging station" in q.alternatives
    assert parse_question("Where is a good spot?").need is None  # "good" is no need a thing meets
    q = parse_question("Would there happen to be a printer somewhere around Room 246?")
    assert (q.target, q.landmark) == ("printer", "Room 246")  # "there happen": a verb after a subject


def test_a_thing_that_names_a_need_is_searched_with_what_serves_it() -> None:
    assert parse_question("Where would I find a plaster?").alternatives == ["first aid kit"]
    assert parse_question("Where is the locker?").alternatives == []  # a thing itself


def test_a_colour_the_memory_never_saw_is_not_answered_by_the_bare_thing(hand_memory) -> None:
    answer = _ask(hand_memory, "Where did I see that refrigerator, the black one?")  # both are white
    assert answer.refused, answer.reasoning


def test_another_thing_the_sentence_names_is_asked_for_before_refusing(hand_memory) -> None:
    ctx = ToolContext(hand_memory, vlm=resolve("vlm", "fake"), map_reader="rules")
    from dataclasses import replace

    q = parse_question("Where is the gizmo?")
    plan = RulePlanner(ctx, Trace("q")).answer(replace(q, target="gizmo", query="gizmo", phrases=["gizmo", "microwave"]))
    assert plan.position == (42.0, 0.0)


def test_a_named_place_ends_where_its_name_does_and_more_route_and_place_shapes() -> None:
    q = parse_question("I'm sitting in the EE Lounge with a pile of wrappers. Where's the closest trash bin?")
    assert q.start == "EE Lounge" and q.nearest
    assert parse_question("Where is the fire hydrant nearest Room 124?").landmark == "Room 124"
    q = parse_question("I'm leaving the CS Pantry for the Library. Which trash bin is on the route?")
    assert (q.start, q.end) == ("CS Pantry", "Library")
    q = parse_question("In front of me there's a blue key and a potted plant. What room am I standing in?")
    assert q.intent == "where_am_i" and q.things == ["blue key", "potted plant"]


def test_the_agent_is_told_the_offline_parse() -> None:
    summary = parse_question("I'm at 12, -4. Where is the nearest red chair?").summary()
    assert "target: red chair" in summary and "stated position: [12.0, -4.0]" in summary and "nearest: True" in summary
