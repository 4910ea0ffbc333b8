"""Time, duration and yes/no answers from verified sightings on a hand-made memory.

One recording walks along +x, a segment every 3 s (3 s long), 2 m apart. The red toolbox is in
view twice, the library once for a while, a vending machine once, the gym entrance near the end.
Captions are checked by the caption matcher (no VLM), so what a segment shows is its caption.
"""

from __future__ import annotations

import json
from datetime import UTC, datetime, timedelta, timezone
from pathlib import Path

import pytest

from metamemory.agent.temporal import NEEDS_LLM
from metamemory.backends.registry import resolve
from metamemory.memory import Memory
from metamemory.types import MemoryRecord

T0 = datetime(2026, 12, 15, 9, 0, tzinfo=UTC).timestamp()
STEP = 3.0
N = 40
CORRIDOR = "a grey corridor with white walls"
TOOLBOX = "a red toolbox on a wooden bench"
LIBRARY = "the library with tall bookshelves and reading desks"
VENDING = "a vending machine with snacks"
GYM = "the gym entrance with a sign that reads Gym"
SHOWS = {
    **dict.fromkeys(range(5, 9), TOOLBOX),
    **dict.fromkeys(range(12, 20), LIBRARY),
    22: VENDING,
    **dict.fromkeys(range(25, 28), TOOLBOX),
    **dict.fromkeys((31, 32), GYM),
}


def _t(i: int) -> float:
    """The centre time of segment ``i``."""
    return T0 + STEP * i


def _memory(root: Path, shows: dict[int, str], recordings: dict[int, str] | None = None) -> Memory:
    embedder = resolve("embedder", "fake:hash-64")
    memory = Memory.create(root, embedder.name, embedder.dimension, store_uri="memory://", embedder=embedder)
    captions = [shows.get(i, CORRIDOR) for i in range(N)]
    vectors = embedder.embed(captions)
    memory.store.add(
        [
            MemoryRecord(
                f"r-{i:06d}",
                caption,
                v,
                _t(i),
                _t(i) - STEP / 2,
                _t(i) + STEP / 2,
                2.0 * i,
                0.0,
                recording_id=(recordings or {}).get(i, "r"),
                segment_index=i,
            )
            for i, (caption, v) in enumerate(zip(captions, vectors, strict=True))
        ]
    )
    return memory


@pytest.fixture
def memory(tmp_path: Path):
    m = _memory(tmp_path / "mem", SHOWS)
    yield m
    m.close()


def _ask(memory: Memory, question: str, **kw):
    answer = memory.ask(question, **kw)
    return answer, answer.to_json()


LAST_END = _t(N - 1) + STEP / 2  # the default "now": the end of the memory


def test_the_last_and_the_first_sighting(memory):
    answer, data = _ask(memory, "When did I last see the red toolbox?")
    assert data["kind"] == "time" and answer.answered
    assert data["answer"]["unix"] == pytest.approx(_t(27))  # the last segment of the later run
    assert data["answer"]["minutes_ago"] == pytest.approx((LAST_END - _t(27)) / 60, abs=0.01)
    assert datetime.fromisoformat(data["answer"]["time"]).timestamp() == pytest.approx(_t(27), abs=1)
    assert any(e["caption"] == TOOLBOX for e in data["evidence"])

    _, first = _ask(memory, "When did I see the red toolbox for the first time?")
    assert first["answer"]["unix"] == pytest.approx(_t(5))


def test_a_later_now_counts_minutes_from_it_and_keeps_its_zone(memory):
    zone = timezone(timedelta(hours=2))
    now = (datetime.fromtimestamp(LAST_END, UTC) + timedelta(minutes=30)).astimezone(zone)
    _, data = _ask(memory, "When did I last see the red toolbox?", now=now.isoformat())
    assert data["answer"]["minutes_ago"] == pytest.approx((now.timestamp() - _t(27)) / 60, abs=0.01)
    assert data["answer"]["time"].endswith("+02:00") and data["answer"]["now"].endswith("+02:00")
    assert datetime.fromisoformat(data["answer"]["now"]).timestamp() == pytest.approx(now.timestamp(), abs=1)


def test_nothing_after_now_is_an_answer(memory):
    # asked while the robot stood at segment 20: the second sighting had not happened yet
    now = datetime.fromtimestamp(_t(20), UTC).isoformat()
    _, data = _ask(memory, "When did I last see the red toolbox?", now=now)
    assert data["answer"]["unix"] == pytest.approx(_t(8))


def test_leaving_and_entering_are_the_ends_of_the_stay(memory):
    _, left = _ask(memory, "When did I leave the library?")
    _, entered = _ask(memory, "When did I enter the library?")
    assert left["answer"]["unix"] == pytest.approx(_t(19) + STEP / 2)
    assert entered["answer"]["unix"] == pytest.approx(_t(12) - STEP / 2)


def test_an_event_is_timed_by_the_place_it_happened_at(memory):
    """"cross the library" is no caption's words: the library's sightings time the crossing."""
    from metamemory.language.parse.target import event_object

    assert event_object("get off of the brick sidewalk") == "brick sidewalk"
    assert event_object("exit the first building") == "building" and event_object("red car") is None
    answer, crossed = _ask(memory, "When did I cross the library?")
    assert answer.answered and crossed["answer"]["unix"] == pytest.approx(_t(19))
    _, left = _ask(memory, "When did I exit the first library?")
    assert left["answer"]["unix"] == pytest.approx(_t(19) + STEP / 2)


def test_a_duration_spans_the_consecutive_segments(memory):
    answer, data = _ask(memory, "How long was I in the library?")
    assert data["kind"] == "duration"
    assert data["answer"]["minutes"] == pytest.approx(8 * STEP / 60, abs=0.01)
    start = datetime.fromisoformat(data["answer"]["from"]).timestamp()
    end = datetime.fromisoformat(data["answer"]["to"]).timestamp()
    assert (start, end) == pytest.approx((_t(12) - STEP / 2, _t(19) + STEP / 2), abs=1)
    assert answer.value is not None and answer.value.minutes == pytest.approx((end - start) / 60, abs=0.01)


def test_one_missed_segment_is_bridged_two_split_the_run(tmp_path):
    one = {**SHOWS, 15: CORRIDOR}
    two = {**SHOWS, 15: CORRIDOR, 16: CORRIDOR}
    with _memory(tmp_path / "one", one) as m:
        assert _ask(m, "How long was I in the library?")[1]["answer"]["minutes"] == pytest.approx(
            24 / 60, abs=0.01
        )
    with _memory(tmp_path / "two", two) as m:  # 12..14 and 17..19: three segments each
        assert _ask(m, "How long was I in the library?")[1]["answer"]["minutes"] == pytest.approx(
            9 / 60, abs=0.01
        )


def test_a_run_stops_at_the_end_of_its_recording(tmp_path):
    with _memory(tmp_path / "rec", SHOWS, recordings=dict.fromkeys(range(16, N), "other")) as m:
        _, data = _ask(m, "How long was I in the library?")
    assert data["answer"]["minutes"] == pytest.approx(4 * STEP / 60, abs=0.01)  # 12..15 or 16..19


def test_yes_no_with_and_without_a_window(memory):
    _, yes = _ask(memory, "Did I see a vending machine?")
    assert yes["kind"] == "binary" and yes["answer"] == {"value": True}
    assert yes["evidence"][0]["caption"] == VENDING
    _, no = _ask(memory, "Did I see a unicorn?")
    assert no["answer"] == {"value": False} and no["evidence"] == []
    # the vending machine was seen 17 segments before the end: not in the last 30 seconds
    _, recent = _ask(memory, "Did I see a vending machine in the last 30 seconds?")
    assert recent["answer"] == {"value": False}
    _, minutes = _ask(memory, "Did I see a vending machine in the last 2 minutes?")
    assert minutes["answer"] == {"value": True}


def test_on_the_way_to_a_place_is_before_reaching_it(memory):
    # the vending machine came after the library and before the gym
    assert _ask(memory, "Did I pass a vending machine on the way to the gym?")[1]["answer"] == {"value": True}
    assert _ask(memory, "Did I pass a vending machine on the way to the library?")[1]["answer"] == {
        "value": False
    }


def test_a_free_text_question_needs_an_llm(memory):
    answer, data = _ask(memory, "What colour was the toolbox?")
    assert data["kind"] == "text" and data["answer"] is None and not answer.answered
    assert data["reason"] == NEEDS_LLM


def test_position_questions_are_unchanged_and_honour_time_phrases(tmp_path):
    # two recordings: the toolbox in the morning at one place, in the afternoon at another
    shows = {**SHOWS}
    with _memory(tmp_path / "days", shows) as m:
        afternoon = datetime.fromtimestamp(_t(0), UTC).replace(hour=14).timestamp()
        # move the later run (25..27) into the afternoon
        records = m.store.get([f"r-{i:06d}" for i in range(N)])
        for r in records[20:]:
            shift = afternoon - _t(20)
            r.time, r.start_time, r.end_time = r.time + shift, r.start_time + shift, r.end_time + shift
        m.store.add(records[20:])
        plain = m.ask("Where is the red toolbox?")
        assert plain.kind == "position" and plain.position is not None
        now = datetime.fromtimestamp(afternoon, UTC).replace(hour=17).isoformat()
        morning = m.ask("Where was the red toolbox this morning?", now=now)
        assert morning.position is not None and 10.0 <= morning.position[0] <= 16.0  # segments 5..8
        later = m.ask("Where was the red toolbox this afternoon?", now=now)
        assert later.position is not None and 50.0 <= later.position[0] <= 54.0  # segments 25..27
        # a time in a context sentence limits nothing; in the asking sentence it does (last night)
        assert (
            m.ask("I have a meeting at 11:30 pm. Where is the red toolbox?", now=now).position
            == plain.position
        )
        assert m.ask("Where was the red toolbox at 11:30 pm?", now=now).position is None


def test_the_json_shape_of_each_kind(memory):
    shapes = {
        "When did I last see the red toolbox?": ("time", {"time", "unix", "minutes_ago", "now"}),
        "How long was I in the library?": ("duration", {"minutes", "from", "to"}),
        "Did I see a vending machine?": ("binary", {"value"}),
        "Where is the vending machine?": ("position", {"x", "y"}),
    }
    for question, (kind, keys) in shapes.items():
        data = json.loads(json.dumps(memory.ask(question).to_json()))
        assert data["kind"] == kind and set(data["answer"]) == keys, question
        if kind != "position":
            assert data["route"]["waypoints"] == [] and data["seen_from"] is None


def test_a_window_before_the_memory_is_empty(memory):
    before = datetime.fromtimestamp(T0, UTC) - timedelta(days=2)
    answer, data = _ask(memory, "When did I last see the red toolbox?", now=before.isoformat())
    assert not answer.answered and data["answer"] is None and "no memory" in data["reason"]


def _agent_llm(*finals: dict, search: str = "red toolbox"):
    """An agent LLM that calls SSR once, then ``final_answer`` with each of ``finals`` in turn (a
    rejected one is answered again by the next)."""
    from metamemory.agent.loop import FINAL_ANSWER
    from metamemory.backends.base import ChatReply, ToolCall
    from metamemory.backends.fake import ScriptedLLM

    def step(name: str, **args) -> ChatReply:
        return ChatReply(content=None, tool_calls=[ToolCall(f"c-{name}", name, args, json.dumps(args))])

    return ScriptedLLM(
        replies=[step("ssr", target=search)] + [step(FINAL_ANSWER, reasoning="seen there", **f) for f in finals]
    )


def _iso(t: float) -> str:
    return datetime.fromtimestamp(t, UTC).isoformat()


def test_planner_rules_with_an_llm_still_answers_when_by_the_rules(memory):
    llm = _agent_llm({"time": _iso(_t(25)), "evidence_ids": ["r-000025"]})
    answer = memory.ask("When did I last see the red toolbox?", llm=llm, planner="rules")
    assert answer.kind == "time" and answer.answered and llm.calls == []


def test_the_agent_answers_a_time_in_the_askers_zone(memory):
    llm = _agent_llm({"time": str(_t(25)), "evidence_ids": ["r-000025"]})
    paris = datetime.fromtimestamp(LAST_END, timezone(timedelta(hours=1)))
    answer, data = _ask(memory, "When did I last see the red toolbox?", llm=llm, now=paris.isoformat())
    assert answer.kind == "time" and data["answer"]["unix"] == pytest.approx(_t(25))
    assert data["answer"]["time"].endswith("+01:00")
    assert data["answer"]["minutes_ago"] == pytest.approx((LAST_END - _t(25)) / 60.0, abs=0.01)
    assert [e["id"] for e in data["evidence"]] == ["r-000025"]
    assert "memory spans" in llm.calls[0]["messages"][1]["content"]  # told the span and now


def test_a_time_outside_the_memory_is_sent_back_to_the_agent(memory):
    a_day_before = _iso(T0 - 86400)
    llm = _agent_llm(
        {"time": a_day_before, "evidence_ids": ["r-000025"]},
        {"time": "around noon", "evidence_ids": ["r-000025"]},
        {"time": _iso(_t(25)), "evidence_ids": ["r-000025"]},
    )
    answer = memory.ask("When did I last see the red toolbox?", llm=llm)
    assert answer.answered and answer.value.unix == pytest.approx(_t(25))
    errors = [m["content"] for m in llm.calls[-1]["messages"] if m["role"] == "tool" and "error" in m["content"]]
    assert any("outside the memory" in e for e in errors) and any("is not a time" in e for e in errors)


def test_the_agent_answers_a_duration_from_its_two_ends(memory):
    llm = _agent_llm(
        {"start": _iso(_t(20)), "end": _iso(_t(12)), "evidence_ids": ["r-000012"]},  # the wrong way round
        {"start": _iso(_t(12)), "end": _iso(_t(20)), "evidence_ids": ["r-000012", "r-000016"]},
        search="library",
    )
    answer, data = _ask(memory, "How long was I in the library?", llm=llm)
    assert answer.kind == "duration" and data["answer"]["minutes"] == pytest.approx(8 * STEP / 60.0, abs=0.01)
    assert any("before start" in m["content"] for m in llm.calls[-1]["messages"] if m["role"] == "tool")


def test_the_agent_may_say_no_without_evidence_but_not_yes(memory):
    no = memory.ask("Did I see a unicorn?", llm=_agent_llm({"answer": False, "evidence_ids": []}, search="unicorn"))
    assert no.kind == "binary" and no.value.value is False and no.evidence == []
    llm = _agent_llm(
        {"answer": True, "evidence_ids": []}, {"answer": True, "evidence_ids": ["r-000022"]}, search="vending machine"
    )
    yes = memory.ask("Did I see a vending machine?", llm=llm)
    assert yes.value.value is True and [e.id for e in yes.evidence] == ["r-000022"]
    assert len(llm.calls) == 3  # the yes without evidence was sent back


def test_a_free_text_question_is_answered_by_the_agent_in_words(memory):
    llm = _agent_llm({"text": "  red,\n with a wooden bench ", "evidence_ids": ["r-000006"]})
    answer, data = _ask(memory, "What colour was the toolbox?", llm=llm)
    assert answer.kind == "text" and data["answer"] == {"text": "red, with a wooden bench"}
    final = llm.calls[-1]["tools"][-1]["function"]
    assert final["name"] == "final_answer" and "text" in final["parameters"]["required"]
    assert "x" not in final["parameters"]["properties"]


def test_a_lone_confirmation_no_caption_supports_is_no_sighting(memory):
    """A VLM that says yes to a corridor (as a real one now and then does) does not make a "yes";
    the same yes on a memory whose caption names the thing does."""
    from metamemory.backends.base import Verification
    from metamemory.backends.fake import ScriptedVLM

    class Slips(ScriptedVLM):
        """Says yes for one corridor memory and the vending machine's, keeping their captions."""

        def verify(self, image, record, target):
            return Verification(record.id == "r-000003" or record.caption == VENDING, record.caption)

    answer = memory.ask("Did I see a unicorn?", vlm=Slips())
    assert answer.value.value is False and "no caption supports" in answer.reasoning
    assert memory.ask("Did I see a vending machine?", vlm=Slips()).value.value is True


def test_a_verb_of_position_is_not_part_of_the_thing():
    from metamemory.language.parse import parse_question

    assert parse_question("Where did the blue ball stand yesterday?").target == "blue ball"
    assert parse_question("Where did my keys end up?").target == "keys"


def test_a_later_slip_of_the_vlm_is_not_the_last_sighting(memory):
    """A VLM yes on a corridor after the toolbox's last run (no caption names it there) does not
    become "the last time I saw it"."""
    from metamemory.backends.base import Verification
    from metamemory.backends.fake import ScriptedVLM

    class Slips(ScriptedVLM):
        def verify(self, image, record, target):
            return Verification(record.caption == TOOLBOX or record.id == "r-000036", record.caption)

    answer = memory.ask("When did I last see the red toolbox?", vlm=Slips())
    assert answer.value.unix == pytest.approx(_t(27))


def test_the_agent_is_told_the_memory_span_and_now_and_may_bound_its_searches(memory):
    """The LLM agent's time tools: SSR takes after/before, and the first message says when the
    memory spans and what now is, so the model can write those bounds."""
    from metamemory.agent.loop import FINAL_ANSWER
    from metamemory.backends.base import ChatReply, ToolCall
    from metamemory.backends.fake import ScriptedLLM

    def step(name: str, **args) -> ChatReply:
        return ChatReply(content=None, tool_calls=[ToolCall(f"c-{name}", name, args, json.dumps(args))])

    after = datetime.fromtimestamp(_t(20), UTC).isoformat()
    llm = ScriptedLLM(replies=[
        step("ssr", target="red toolbox", after=after),
        step(FINAL_ANSWER, x=50.0, y=0.0, evidence_ids=["r-000025"], reasoning="seen there"),
    ])
    answer = memory.ask("Where was the red toolbox most recently?", llm=llm, now=LAST_END)
    first = json.dumps(llm.calls[0]["messages"])
    assert "The memory spans" in first and datetime.fromtimestamp(LAST_END, UTC).isoformat()[:16] in first
    ssr = answer.trace.tool_calls("ssr")[0]
    assert ssr.error is None and all(c.time >= _t(20) for c in ssr.result.candidates)


def test_a_short_window_is_read_whole_before_a_no(memory, monkeypatch):
    """Retrieval ranks whole captions and may miss one that names the thing: a window of at most
    READ_WHOLE_MAX memories is checked one by one before answering "no"; a longer one is not."""
    from metamemory.agent.planner import RulePlanner
    from metamemory.agent.sightings import READ_WHOLE_MAX

    monkeypatch.setattr(RulePlanner, "gather", lambda self, queries, around=None, probe=None: [])
    assert N > READ_WHOLE_MAX >= 20
    short = memory.ask("Did I see a vending machine in the last minute?")  # 20 memories, segment 22 in them
    assert short.value.value is True and [e.id for e in short.evidence] == ["r-000022"]
    assert "read the window's 20 memories whole" in json.dumps(short.trace.to_json())
    whole = memory.ask("Did I see a vending machine?")  # all 40: not read whole
    assert whole.value.value is False


@pytest.mark.parametrize(
    "question",
    ["When was the first time I saw the red toolbox?", "When did I see the red toolbox for the first time?"],
)
def test_the_first_time_is_read_once_with_the_other_time_phrases(memory, question):
    # the order phrase is cut out with the window phrases; the order it gave stays the question's
    _, data = _ask(memory, question)
    assert data["answer"]["unix"] == pytest.approx(_t(5))
