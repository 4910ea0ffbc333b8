"""README.md's "The simulated campus, the demo and the evaluation" works as written.

Every shell block of that section is extracted and run, command by command, through the real
CLI (in process, in a temporary folder), on the SMALL campus with cheap settings. What is changed
is listed in SUBSTITUTIONS and ENVIRONMENT below, each with its reason, so that any other edit of
those README lines is tested as written and the README cannot drift from the code. About a
minute on 2 cores.
"""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
SECTION = "## The simulated campus, the demo and the evaluation"

#: (pattern, replacement, why); applied in order to each command line
SUBSTITUTIONS = [
    (r"--size medium", "--size small", "the small campus renders in seconds"),
    (r"(metamemory sim world .*)", r"\1 --per-category 2 --no-progress", "2 questions per category"),
    (r"--sim medium:1,2,3", "--sim small:1 --per-category 2", "one small world, 2 questions per category"),
    (r"--seeds 3", "--seeds 1", "one seed"),
    (r"--sweep-drop-rates 0,0.2,0.4,0.6", "--sweep-drop-rates 0,0.6", "two drop rates"),
    (r"\s*\[--llm [^]]*\]", "", "[...] is optional: no model endpoint is reachable in tests"),
    (r"^metamemory demo$", "metamemory demo --size small --per-category 2", "the small campus"),
    (r"(metamemory (?:eval|demo|build) .*)", r"\1 --no-progress", "no progress bars in test logs"),
    (r"--dataset SpaceLocQA/ --memory mem-seq0", "--dataset SpaceLocQA/ --memory mem",
     "SpaceLocQA/ cannot be downloaded: a release of that layout is made from the campus recording, "
     "whose memory is mem"),
]  # fmt: skip


#: (variable, value, why): set for every command
ENVIRONMENT = [
    ("METAMEMORY_EMBEDDER", "fake:hash-64",
     "build, ask and eval embed with the hashing fake instead of the bundled MiniLM, which costs "
     "~0.3 s a query on a loaded 2-core machine and these commands ask hundreds; the demo (no "
     "--embedder, it ignores the setting) still runs the real one"),
]  # fmt: skip


def section_text(section: str) -> str:
    text = README.read_text(encoding="utf-8")
    start = text.index(section)
    end = text.find("\n## ", start + len(section))
    return text[start : end if end > 0 else None]


def readme_commands(section: str = SECTION) -> list[str]:
    """The section's shell commands: continuation lines joined, comments and blank lines dropped."""
    blocks = re.findall(r"```(?:bash|sh|console)\n(.*?)```", section_text(section), re.S)
    commands = []
    for block in blocks:
        for line in block.replace("\\\n", " ").splitlines():
            if shlex.split(line, comments=True):  # not blank, not only a comment
                commands.append(" ".join(re.sub(r"\s+#[^'\"]*$", "", line).split()))
    return commands


def substitute(command: str) -> str:
    for pattern, replacement, _why in SUBSTITUTIONS:
        command = re.sub(pattern, replacement, command)
    return command


def write_spacelocqa(root: Path, campus: Path, n: int = 3) -> Path:
    """A SpaceLocQA-layout release whose sequence 0 is the campus recording (frames and poses),
    with ``n`` of the campus questions, each answered at the frame nearest its true position."""
    seq = root / "0"
    seq.mkdir(parents=True)
    (seq / "camera").symlink_to(campus / "camera", target_is_directory=True)
    (seq / "odometry.txt").write_text((campus / "odometry.txt").read_text())
    poses = [
        [float(v) for v in line.split()[:3]] for line in (campus / "odometry.txt").read_text().splitlines()
    ]
    questions = json.loads((campus / "questions.json").read_text())[:n]
    rows, entries = [], []
    for k, q in enumerate(questions):
        t = min(poses, key=lambda p: (p[1] - q["answer"][0]) ** 2 + (p[2] - q["answer"][1]) ** 2)[0]
        qid = f"0_{q['category'].title()}_q{k}"
        rows.append(f'{qid},0,"{q["question"]}",{t:.6f},position,,[position],spatial')
        entries.append(
            {"id": qid, "category": q["category"], "start_time": poses[0][0], "end_time": poses[-1][0]}
        )
    header = 'UUID,Seq ID,Question,"Timestamp with answer","Type (binary, position, time, text)",Text answer'
    (root / "spacelocqa.csv").write_text(header + "\n" + "\n".join(rows) + "\n")
    (seq / "spacelocqa_unfilled.json").write_text(json.dumps({"data": entries}))
    return root


def test_the_section_has_the_commands_the_substitutions_expect():
    commands = readme_commands()
    programs = {c.split()[1] for c in commands}
    assert {"sim", "build", "ask", "demo", "eval"} <= programs
    assert all(c.startswith("metamemory ") for c in commands)
    changed = {p for p, _, _ in SUBSTITUTIONS if any(re.search(p, c) for c in commands)}
    assert changed == {p for p, _, _ in SUBSTITUTIONS}, "a substitution no longer matches the README"


@pytest.mark.slow
def test_every_command_of_the_section_runs(tmp_path, monkeypatch, capsys):
    from metamemory.cli import main

    monkeypatch.chdir(tmp_path)
    for variable, value, _why in ENVIRONMENT:
        monkeypatch.setenv(variable, value)
    for command in readme_commands():
        command = substitute(command)
        if "--dataset SpaceLocQA/" in command:
            write_spacelocqa(tmp_path / "SpaceLocQA", tmp_path / "campus")
        argv = shlex.split(command)
        assert main(argv[1:]) == 0, f"README command failed: {command}\n{capsys.readouterr().err}"
        out = capsys.readouterr().out
        if argv[1] == "eval":
            report = Path(argv[argv.index("--out") + 1]) / "report.md"
            assert report.is_file() and "Success rate" in report.read_text(), command
        if argv[1] == "ask":
            assert out.startswith("answer    ("), out
    assert (tmp_path / "campus" / "questions.json").is_file()
    assert (tmp_path / "demo-out" / "report.html").is_file()


# ---- the user guide's own sections, over a captions file -------------------------------------

#: the sections whose commands run here, on a memory built from a captions file made below
GUIDE = ("## Using it on your own recordings", "## Asking")
#: (pattern, why): commands of those sections that cannot run offline, each with its reason
NOT_OFFLINE = [
    (r"--vlm (openai|ollama|vllm):", "needs a model endpoint (none is reachable here; tested against a fake server)"),
    (r"--llm openai:", "needs an LLM endpoint"),
]  # fmt: skip
#: things the guide's questions name, placed on a corridor so that each has an answer
GUIDE_CAPTIONS = {3: "a restroom door with a sign", 5: "a red vending machine next to a door",
                  8: "a red fire extinguisher on the wall", 12: "A sign reads 'Library'. Shelves of books.",
                  13: "the Library reading room, a black bar stool", 20: "A sign reads 'Gym'. A gym entrance."}  # fmt: skip


def guide_commands() -> list[tuple[str, str | None]]:
    """(command, why it is not run or None) for every command of the GUIDE sections."""
    out = []
    for section in GUIDE:
        for command in readme_commands(section):
            why = next((w for p, w in NOT_OFFLINE if re.search(p, command)), None)
            out.append((re.sub(r"\s*\[([^]]*)\]", r" \1", command).strip(), why))  # [optional] given
    return out


def test_the_guide_has_commands_that_run_offline():
    runs = [c for c, why in guide_commands() if why is None]
    assert {shlex.split(c)[1] for c in runs} >= {"build", "inspect", "ask", "route"}, runs
    assert len(runs) >= 7, runs


@pytest.mark.slow
def test_every_offline_command_of_the_guide_runs(tmp_path, monkeypatch, capsys):
    from metamemory.cli import main

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("METAMEMORY_EMBEDDER", "fake:hash-64")
    from recording_fixtures import write_corridor_captions

    write_corridor_captions(tmp_path / "captions.json", specials=GUIDE_CAPTIONS)
    ran = []
    for command, why in guide_commands():
        if why is not None:
            continue
        argv = shlex.split(command)
        assert main(argv[1:]) == 0, f"README command failed: {command}\n{capsys.readouterr().err}"
        out = capsys.readouterr().out
        if "--json" in argv and argv[1] in ("ask", "route"):
            json.loads(out)  # one JSON document, as the guide says
        ran.append(argv[1])
    assert (tmp_path / "overview.png").is_file() and "build" in ran and "ask" in ran
    # the guide's Python snippet, as written, over the same memory
    snippet = re.search(r"```python\n(.*?)```", section_text("## Asking"), re.S).group(1)
    exec(compile(snippet, "README.md (Asking)", "exec"), {})
    printed = capsys.readouterr().out
    assert printed.startswith("(26.0, 0.0) ['"), printed  # the bar stool's memory, its evidence ids
