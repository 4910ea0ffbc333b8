"""open_models: the VLM and LLM a command uses over a memory."""

from __future__ import annotations

import json
from pathlib import Path

from metamemory.backends.fake import ScriptedLLM, ScriptedVLM
from metamemory.backends.sim import SimulatedVLM
from metamemory.config import Settings
from metamemory.models import open_models


class _Memory:
    def __init__(self, paths: dict[str, Path]) -> None:
        self.paths = paths

    def recording_paths(self) -> dict[str, Path]:
        return self.paths


def _sim_world(root: Path) -> Path:
    root.mkdir(parents=True)
    (root / "world.json").write_text(json.dumps({"version": 1, "seed": 0, "size": "small", "rooms": [],
                                                 "objects": [], "signs": []}))  # fmt: skip
    (root / "visibility.jsonl").write_text("")
    return root


def test_a_simulated_memory_gets_the_sim_perception(tmp_path):
    memory = _Memory({"rec": _sim_world(tmp_path / "w")})
    vlm, llm = open_models(memory, Settings(), seed=3)
    assert isinstance(vlm, SimulatedVLM) and vlm.seed == 3 and llm is None


def test_other_memories_get_no_vlm_unless_one_is_named(tmp_path):
    (tmp_path / "real").mkdir()
    sim = _sim_world(tmp_path / "w")
    for paths in ({}, {"a": tmp_path / "real"}, {"a": tmp_path / "real", "b": sim}):
        assert open_models(_Memory(paths), Settings()) == (None, None)
    vlm, llm = open_models(_Memory({"a": tmp_path / "real"}), Settings(vlm="fake", llm="fake"))
    assert isinstance(vlm, ScriptedVLM) and isinstance(llm, ScriptedLLM)


def test_a_named_vlm_wins_over_the_simulated_default(tmp_path):
    vlm, _ = open_models(_Memory({"rec": _sim_world(tmp_path / "w")}), Settings(vlm="fake"))
    assert isinstance(vlm, ScriptedVLM)


def test_one_rule_for_the_default_vlm(tmp_path):
    from metamemory.models import default_vlm_spec

    sim, real = _sim_world(tmp_path / "w"), tmp_path / "real"
    real.mkdir()
    assert default_vlm_spec({"a": sim}) == "sim"  # what build, ask, serve, mcp and Memory.ask pick
    assert default_vlm_spec({"a": sim}, "openai:gpt-4o") == "openai:gpt-4o"  # a named one wins
    assert default_vlm_spec({"a": real}) is None and default_vlm_spec({}) is None
