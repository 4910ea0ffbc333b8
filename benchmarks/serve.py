"""Serving under load: ``metamemory serve`` answering POST /v1/ask from concurrent clients, with and
without a robot posting segments, and ``metamemory ask --server`` end to end. Loopback only.

The memory: N synthetic memories (default 100,000) along a long smooth random walk (1 m/s, one
memory per 3 s, as in ``query.py``) through a ~1 km campus of 25 m rooms (each a room type of the
simulated campus with its furniture, colours and name sign), captioned by the simulated captioner's
own sentence templates. Built quickly as ``query.py`` builds its memories, written straight into
the store, but with real embeddings: only the few thousand distinct captions (room x view) are
embedded with the real model (memories of one room share one of its views, as a robot walking
through a room sees the same things), so retrieval is semantically real. Built once into
``--work`` (reused when it is already there) and copied for each run, so the posted segments of
one run never leak into the next.

Measured in one run, in this order (nothing else runs meanwhile):

1. reference, in process: :class:`MemoryService` opened on the same memory in a child process,
   the same questions asked one at a time (``service.ask``: no HTTP, no concurrency);
2. reference, cold: ``metamemory ask Q --memory MEM`` once, a fresh process;
3. a real ``metamemory serve --port 0`` subprocess (offline rule planner, the embedder loaded
   once); after one untimed round of every question, the same questions from one HTTP client
   (what HTTP alone adds), then ``metamemory ask Q --server URL`` 5 times (median);
4. phase 1: C keep-alive clients (default 20) asking the rotating questions back to back for S s;
5. phase 2: the same while a poster sends new unique segments at R segments/s (default 10) to
   POST /v1/segments, one per request (``--ingest-batch`` to send more per request); then the count
   check (count == N + acknowledged; after the server stopped, every id stored once) and a re-post
   of acknowledged segments (none stored again).

Clients are closed loop (the next question as soon as the reply is in, no think time), so with C
clients the latency is about C / throughput (Little's law): the table says what that implies. A
request slower than ``--request-timeout`` (60 s) is an error; after an error a client pauses 0.5 s
(the 503 says "retry in a moment"). Every error counts as a miss in the latency targets. The
"planner" column and the per-tool split come from each answer's trace (server side), so they
separate the planner's own time from queueing, HTTP and JSON.

Targets (issue: serving): warm POST /v1/ask p50 <= 60 ms and p99 <= 250 ms with 20 clients for
60 s, 0 errors, the same while ingesting 10 segments/s; ``ask --server`` <= 0.5 s.

    python benchmarks/serve.py [--memories 100000] [--clients 20] [--seconds 60] [--ingest-rate 10]
                               [--ingest-batch 1] [--embedder st:all-MiniLM-L6-v2] [--work DIR]
                               [--request-timeout 60] [--time-limit 1800] [--quick]

``--quick``: 2,000 memories, 5 clients, 5 s per phase (a smoke run; its figures mean nothing
against the targets). Processes run with the environment as it is (PYTHONDONTWRITEBYTECODE=1 here).
"""

from __future__ import annotations

import argparse
import contextlib
import http.client
import json
import math
import os
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_EMBEDDER = "st:all-MiniLM-L6-v2"
#: bump when the built memory changes: an older one in --work is rebuilt
BUILD_VERSION = 1
CELL_M = 25.0
SPAN_M = 1000.0
STEP_S = 3.0
T0 = 1_700_000_000.0
VIEWS_PER_ROOM = 3
#: seconds one HTTP request may take before it counts as an error (--request-timeout)
REQUEST_TIMEOUT = 60.0
#: seconds a client waits after an error before it asks again (the 503 says "retry in a moment";
#: a client retrying at once would only burn the CPU the server needs)
ERROR_BACKOFF_S = 0.5
SERVER_START_TIMEOUT = 300.0
CLI_QUESTION = "Where is the nearest vending machine?"
CLI_RUNS = 5

TARGET_P50_MS = 60.0
TARGET_P99_MS = 250.0
TARGET_CLIENTS = 20
TARGET_SECONDS = 60.0
TARGET_INGEST_RATE = 10.0
TARGET_MEMORIES = 100_000
TARGET_ASK_SERVER_S = 0.5

#: room types and how often they occur (corridors join the rest)
ROOM_WEIGHTS = {
    "corridor": 5,
    "office": 3,
    "classroom": 2,
    "meeting room": 1,
    "kitchen": 1,
    "restroom": 1,
    "lab": 1,
    "lounge": 1,
    "storage": 1,
    "library": 1,
    "gym": 1,
    "cafeteria": 1,
    "student center": 1,
    "bank": 1,
    "street": 2,
    "soccer field": 1,
    "basketball court": 1,
    "parking lot": 1,
    "garden": 1,
}
#: named after their building ("the Cedar Hall library"); numbered rooms get "Office 1234"
BUILDING_ROOMS = frozenset(
    {"kitchen", "lab", "lounge", "library", "gym", "cafeteria", "student center", "bank"}
)
NUMBERED_ROOMS = frozenset({"office", "classroom", "meeting room", "restroom", "storage"})
TREES = (
    "Maple",
    "Cedar",
    "Birch",
    "Oak",
    "Pine",
    "Willow",
    "Aspen",
    "Elm",
    "Hazel",
    "Rowan",
    "Alder",
    "Larch",
)
HALLS = ("Hall", "House", "Building", "Center", "Annex", "Pavilion")
DIRECTIONS = ("north", "south", "east", "west")


class BenchTimeout(Exception):
    """The --time-limit ran out."""


# ---- the synthetic campus and its memory -----------------------------------------------------


@dataclass
class Room:
    cell: tuple[int, int]
    kind: str
    name: str | None
    objects: list[tuple[str, str | None]]  # (kind, colour)
    centre: tuple[float, float]


def trajectory(n: int, seed: int = 0) -> np.ndarray:
    """query.py's walk: 3 m between consecutive memories, reflected into the campus square."""
    rng = np.random.default_rng(seed)
    heading = np.cumsum(rng.normal(0, 0.15, size=n))
    steps = 3.0 * np.stack([np.cos(heading), np.sin(heading)], axis=1)
    xy = np.cumsum(steps, axis=0)
    return np.abs((xy + SPAN_M) % (2 * SPAN_M) - SPAN_M)


def cell_of(x: float, y: float) -> tuple[int, int]:
    last = int(SPAN_M / CELL_M) - 1
    return min(last, max(0, int(x // CELL_M))), min(last, max(0, int(y // CELL_M)))


def room(cell: tuple[int, int]) -> Room:
    """The room at ``cell``: seeded by the cell alone, so every run and every process agrees."""
    from metamemory.sim.catalog import CONTENTS, KINDS

    cx, cy = cell
    rng = np.random.default_rng([7, cx, cy])
    kinds = list(ROOM_WEIGHTS)
    weights = np.array([ROOM_WEIGHTS[k] for k in kinds], dtype=float)
    kind = kinds[int(rng.choice(len(kinds), p=weights / weights.sum()))]
    block = (cx // 5) * 8 + cy // 5
    building = f"{TREES[block % len(TREES)]} {HALLS[block // len(TREES) % len(HALLS)]}"
    if kind in BUILDING_ROOMS:
        name: str | None = f"{building} {kind}"
    elif kind in NUMBERED_ROOMS:
        name = f"{kind.title()} {1000 + cx * 40 + cy}"
    else:
        name = None
    objects: list[tuple[str, str | None]] = []
    for what, lo, hi in CONTENTS[kind]:
        colours = KINDS[what].colors
        for _ in range(int(rng.integers(lo, hi + 1))):
            objects.append((what, str(rng.choice(colours)) if colours else None))
    centre = ((cx + 0.5) * CELL_M, (cy + 0.5) * CELL_M)
    return Room(cell, kind, name, objects, centre)


def view_caption(r: Room, view: int, extra_sign: str | None = None) -> str:
    """One view of a room in the simulated captioner's words (some of its objects, maybe its sign)."""
    from metamemory.backends.sim.captions import compose_caption
    from metamemory.backends.sim.truth import Observation, SeenObject

    rng = np.random.default_rng([11, *r.cell, view])
    seen = [o for o in r.objects if rng.random() < 0.7] or r.objects[:1]
    signs = [r.name] if r.name and rng.random() < 0.6 else []
    if extra_sign:
        signs.append(extra_sign)
    objects = [SeenObject(f"o{i}", k, c, 1.0, 2.0) for i, (k, c) in enumerate(seen)]
    key = f"{r.cell[0]}-{r.cell[1]}-{view}-{extra_sign or ''}"
    return compose_caption(Observation(r.name, r.kind, signs, objects), objects, key)


def build_memory(root: Path, n: int, embedder_name: str) -> dict[str, Any]:
    """The memory of ``n`` memories at ``root`` (see the module docs); returns facts about the build."""
    from metamemory import Memory, MemoryRecord
    from metamemory.backends.registry import resolve
    from metamemory.tools.context import caption_stats

    t0 = time.perf_counter()
    embedder = resolve("embedder", embedder_name)
    load = getattr(embedder, "load", None)
    if load is not None:
        load()
    xy = trajectory(n)
    heading = np.arctan2(np.diff(xy[:, 1], prepend=xy[0, 1]), np.diff(xy[:, 0], prepend=xy[0, 0]))
    views = np.random.default_rng(5).integers(0, VIEWS_PER_ROOM, size=n)
    cells = [cell_of(float(x), float(y)) for x, y in xy]
    rooms: dict[tuple[int, int], Room] = {}
    keys = sorted({(c, int(v)) for c, v in zip(cells, views, strict=True)})
    for c, _ in keys:
        if c not in rooms:
            rooms[c] = room(c)
    texts = [view_caption(rooms[c], v) for c, v in keys]
    t_embed = time.perf_counter()
    vectors = np.asarray(embedder.embed(texts), dtype=np.float32)
    embed_s = time.perf_counter() - t_embed
    index = {k: i for i, k in enumerate(keys)}
    memory = Memory.create(root, embedder.name, embedder.dimension, embedder=embedder)
    try:
        batch = 5000
        for start in range(0, n, batch):
            records = []
            for i in range(start, min(n, start + batch)):
                j = index[(cells[i], int(views[i]))]
                t = T0 + STEP_S * i
                records.append(
                    MemoryRecord(
                        f"bench-{i:07d}",
                        texts[j],
                        vectors[j],
                        t,
                        t - STEP_S / 2,
                        t + STEP_S / 2,
                        float(xy[i, 0]),
                        float(xy[i, 1]),
                        0.0,
                        float(heading[i]),
                        recording_id="bench",
                        segment_index=i,
                    )
                )
            memory.store.add(records)
        flush = getattr(memory.store, "flush", None)
        if callable(flush):
            flush()
        memory.finish_recording("bench", n, True, format="captions")
        # what a server's start would otherwise compute: the map and the word statistics, saved
        memory.topomap().components()
        caption_stats(memory)
    finally:
        memory.close()
    return {
        "n": n,
        "embedder": embedder.name,
        "distinct_captions": len(texts),
        "rooms": len(rooms),
        "embed_s": round(embed_s, 1),
        "build_s": round(time.perf_counter() - t0, 1),
        "version": BUILD_VERSION,
    }


def built_memory(work: Path, n: int, embedder_name: str) -> tuple[Path, dict[str, Any], bool]:
    """The pristine built memory in ``work`` (built now unless an identical one is there)."""
    slug = re.sub(r"[^A-Za-z0-9._-]+", "_", embedder_name)
    root = work / f"memory-{n}-{slug}"
    marker = work / f"memory-{n}-{slug}.json"
    if marker.exists() and root.exists():
        facts = json.loads(marker.read_text())
        if facts.get("version") == BUILD_VERSION and facts.get("n") == n:
            return root, facts, True
    shutil.rmtree(root, ignore_errors=True)
    marker.unlink(missing_ok=True)
    facts = build_memory(root, n, embedder_name)
    marker.write_text(json.dumps(facts))
    return root, facts, False


def questions(n: int, count: int, seed: int = 3) -> list[tuple[str, str]]:
    """``count`` (template, question) pairs in the simulated campus' templates (``sim.questions``:
    basic, local, global), about rooms and objects the memory's walk passes through."""
    from metamemory.sim.vocabulary import article, display_kind

    rng = np.random.default_rng(seed)
    xy = trajectory(n)
    picks = xy[rng.integers(0, n, size=400)]
    rooms = [room(cell_of(float(x), float(y))) for x, y in picks]
    furnished = [r for r in rooms if len({k for k, _ in r.objects}) >= 3]
    named = [r for r in rooms if r.name]
    things = [(k, c) for r in rooms for k, c in r.objects]

    def noun(o: tuple[str, str | None]) -> str:
        return f"{o[1]} {display_kind(o[0])}" if o[1] else display_kind(o[0])

    def three(r: Room) -> str:
        chosen, kinds = [], set()
        for o in r.objects:
            if o[0] not in kinds:
                chosen.append(article(noun(o)))
                kinds.add(o[0])
        return ", ".join(chosen[:2]) + " and " + chosen[2]

    def pick(items: list[Any]) -> Any:
        return items[int(rng.integers(0, len(items)))]

    makers = [
        ("attribute", lambda: f"Where can I find the {noun(pick(things))}?"),
        ("unique_kind", lambda: f"Where is the {display_kind(pick(things)[0])}?"),
        ("room_by_objects", lambda: f"Which room has {three(pick(furnished))}?"),
        ("where_am_i", lambda: f"I see {three(pick(furnished))}. Where am I?"),
        (
            "nearest_from_point",
            lambda: "I am at [{:.1f}, {:.1f}]. Where is the nearest {}?".format(
                *pick(list(picks)), display_kind(pick(things)[0])
            ),
        ),
        (
            "on_route",
            lambda: (
                f"Where is the {display_kind(pick(things)[0])} on the route from {pick(named).name} to {pick(named).name}?"
            ),
        ),
        ("near_landmark", lambda: f"Where is the {display_kind(pick(things)[0])} near {pick(named).name}?"),
        (
            "direction_of_landmark",
            lambda: (
                f"Where is the nearest {display_kind(pick(things)[0])} {pick(list(DIRECTIONS))} of {pick(named).name}?"
            ),
        ),
    ]
    out: dict[str, str] = {}
    for i in range(50 * count):  # distinct questions, the templates in turn
        template, make = makers[i % len(makers)]
        for _ in range(20):
            q = make()
            if q not in out:
                out[q] = template
                break
        if len(out) == count:
            break
    return [(t, q) for q, t in out.items()]


def posted_segments(n: int, count: int) -> list[dict[str, Any]]:
    """``count`` new segments a robot posts: the walk goes on from where the memory ends, each
    caption carries a sign of its own, so every segment (and its id) is new."""
    xy = trajectory(n)
    rng = np.random.default_rng(9)
    heading = float(rng.uniform(0, 2 * math.pi))
    x, y = float(xy[-1, 0]), float(xy[-1, 1])
    out = []
    for k in range(count):
        heading += float(rng.normal(0, 0.15))
        x = abs((x + 3.0 * math.cos(heading) + SPAN_M) % (2 * SPAN_M) - SPAN_M)
        y = abs((y + 3.0 * math.sin(heading) + SPAN_M) % (2 * SPAN_M) - SPAN_M)
        r = room(cell_of(x, y))
        caption = view_caption(r, int(rng.integers(0, VIEWS_PER_ROOM)), extra_sign=f"Delivery {k:05d}")
        out.append(
            {
                "caption": caption,
                "time": T0 + STEP_S * (n + k),
                "position": [round(x, 3), round(y, 3), 0.0],
                "yaw": round(heading, 4),
                "recording": "robot-live",
            }
        )
    return out


# ---- child processes: the in-process reference and the store check ---------------------------


def child_reference(
    memory: str, embedder: str, question_list: list[str], rounds: int, seconds: float
) -> dict:
    """service.ask for every question, one at a time: one untimed round, then ``rounds`` timed ones
    (fewer if ``seconds`` run out)."""
    from metamemory.config import load_settings
    from metamemory.serve.service import MemoryService

    t = time.perf_counter()
    service = MemoryService.open(memory, load_settings(embedder=embedder), workers=1)
    open_s = time.perf_counter() - t
    try:
        for q in question_list:
            service.ask(q)
        samples: list[float] = []
        asked: list[str] = []
        traces: list[dict] = []
        deadline = time.perf_counter() + seconds
        for _ in range(rounds):
            for q in question_list:
                t = time.perf_counter()
                result = service.ask(q)
                samples.append(time.perf_counter() - t)
                asked.append(q)
                traces.append(trace_summary(result))
            if time.perf_counter() > deadline:
                break
        return {"open_s": open_s, "latencies": samples, "questions": asked, "traces": traces}
    finally:
        service.close()


def child_verify(memory: str, embedder: str, acknowledged: list[str]) -> dict:
    """After the server stopped: every stored id once, and every acknowledged one among them."""
    from metamemory import Memory

    mem = Memory.open(memory, embedder_name=embedder)
    try:
        ids, _, _ = mem.store.positions()
        ids = list(ids)
        stored = set(ids)
        return {
            "count": mem.store.count(),
            "ids": len(ids),
            "distinct": len(stored),
            "acknowledged_missing": sum(i not in stored for i in acknowledged),
            "recorded": mem.stored_count(),
        }
    finally:
        mem.close()


def run_child(kind: str, payload: dict, timeout: float) -> dict:
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
        json.dump(payload, fh)
    try:
        done = subprocess.run(
            [sys.executable, __file__, "--child", kind, "--child-input", fh.name],
            capture_output=True,
            text=True,
            timeout=timeout,
        )
    finally:
        os.unlink(fh.name)
    if done.returncode != 0:
        raise SystemExit(f"child {kind} failed ({done.returncode}):\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


# ---- the server and its clients ----------------------------------------------------------------


def cli_argv() -> list[str]:
    """How `metamemory` runs: the console script next to this interpreter, else -m metamemory."""
    script = Path(sys.executable).with_name("metamemory")
    return [str(script)] if script.exists() else [sys.executable, "-m", "metamemory"]


class Server:
    """A ``metamemory serve --port 0`` subprocess in a session of its own (Milvus Lite's process
    included), its log in a file; :meth:`stop` ends it and everything it started."""

    def __init__(self, memory: Path, embedder: str, log_path: Path) -> None:
        self.log_path = log_path
        self._log = log_path.open("wb")
        argv = [*cli_argv(), "serve", "--memory", str(memory), "--host", "127.0.0.1", "--port", "0"]
        argv += ["--embedder", embedder]
        self.proc = subprocess.Popen(
            argv, stdout=self._log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True
        )
        self.port = 0
        self.banner = ""

    def wait_ready(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        pattern = re.compile(r"^serving .* on http://127\.0\.0\.1:(\d+) ", re.MULTILINE)
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise SystemExit(f"the server exited ({self.proc.returncode}):\n{self.log_tail()}")
            found = pattern.search(self.log_path.read_text(errors="replace"))
            if found:
                self.port = int(found.group(1))
                self.banner = found.group(0).strip()
                break
            time.sleep(0.1)
        else:
            raise SystemExit(f"no banner from the server in {timeout:.0f} s:\n{self.log_tail()}")
        while time.monotonic() < deadline:
            with contextlib.suppress(OSError, http.client.HTTPException):
                conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=5)
                conn.request("GET", "/healthz")
                if conn.getresponse().status == 200:
                    conn.close()
                    return
            time.sleep(0.1)
        raise SystemExit(f"the server did not answer /healthz:\n{self.log_tail()}")

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def log_tail(self, chars: int = 3000) -> str:
        with contextlib.suppress(OSError):
            return self.log_path.read_text(errors="replace")[-chars:]
        return ""

    def stop(self) -> None:
        """Ctrl-C (uvicorn shuts down and closes the memory), then SIGTERM, then SIGKILL, to the
        server's own process group only."""
        if self.proc.poll() is None:
            for sig, wait in ((signal.SIGINT, 30), (signal.SIGTERM, 10), (signal.SIGKILL, 10)):
                with contextlib.suppress(ProcessLookupError):
                    if sig == signal.SIGINT:
                        self.proc.send_signal(sig)
                    else:
                        os.killpg(self.proc.pid, sig)
                try:
                    self.proc.wait(wait)
                    break
                except subprocess.TimeoutExpired:
                    continue
        # whatever it started (Milvus Lite's server) goes with it
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, signal.SIGKILL)
        self._log.close()


class Client:
    """One keep-alive HTTP/1.1 connection (reconnects after an error)."""

    def __init__(self, port: int) -> None:
        self.port = port
        self.conn: http.client.HTTPConnection | None = None

    def post(self, path: str, body: Any) -> tuple[int, Any]:
        data = json.dumps(body).encode()
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        for attempt in (0, 1):
            if self.conn is None:
                self.conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=REQUEST_TIMEOUT)
            try:
                self.conn.request("POST", path, data, headers)
                reply = self.conn.getresponse()
                raw = reply.read()
                return reply.status, json.loads(raw) if raw else None
            except (http.client.RemoteDisconnected, BrokenPipeError, ConnectionResetError):
                # a kept-alive connection the server closed while idle: reconnect once, not an error
                self.close()
                if attempt:
                    raise
        raise AssertionError("unreachable")

    def get(self, path: str) -> tuple[int, Any]:
        if self.conn is None:
            self.conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=REQUEST_TIMEOUT)
        self.conn.request("GET", path)
        reply = self.conn.getresponse()
        return reply.status, json.loads(reply.read())

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
            self.conn = None


def trace_summary(result: dict) -> dict:
    """Seconds the planner took server side (the trace), and by tool."""
    trace = result.get("trace") or {}
    tools: dict[str, float] = {}
    for step in trace.get("steps", []):
        for call in step.get("tool_calls", []):
            tools[call["name"]] = tools.get(call["name"], 0.0) + float(call.get("seconds", 0.0))
    return {
        "seconds": float(trace.get("seconds", 0.0)),
        "tools": tools,
        "answered": result.get("answer") is not None,
    }


@dataclass
class Phase:
    name: str
    clients: int
    latencies: list[float] = field(default_factory=list)
    asked: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    traces: list[dict] = field(default_factory=list)
    wall_s: float = 0.0
    lock: threading.Lock = field(default_factory=threading.Lock)


def ask_loop(
    port: int, qs: list[str], offset: int, phase: Phase, stop: threading.Event, count: int | None
) -> None:
    client = Client(port)
    i = offset
    done = 0
    try:
        while not stop.is_set() and (count is None or done < count):
            q = qs[i % len(qs)]
            i += 1
            t = time.perf_counter()
            try:
                status, body = client.post("/v1/ask", {"question": q})
                error = None if status == 200 else f"HTTP {status}: {str(body)[:200]}"
            except Exception as exc:  # noqa: BLE001 - every failure is an error of the run
                error, body = f"{type(exc).__name__}: {exc}", None
                client.close()
            seconds = time.perf_counter() - t
            with phase.lock:
                if error is None:
                    phase.latencies.append(seconds)
                    phase.asked.append(q)
                    phase.traces.append(trace_summary(body))
                else:
                    phase.errors.append(error)
            done += 1
            if error is not None:
                stop.wait(ERROR_BACKOFF_S)
    finally:
        client.close()


def ask_phase(
    port: int,
    qs: list[str],
    name: str,
    clients: int,
    seconds: float | None,
    count: int | None = None,
    stop: threading.Event | None = None,
) -> Phase:
    """``clients`` threads, each with its own connection, asking back to back (rotating through
    ``qs``, each starting elsewhere) for ``seconds`` or ``count`` questions each. ``stop`` is set
    when the time is up (a poster running alongside stops with it)."""
    phase = Phase(name, clients)
    stop = stop or threading.Event()
    threads = [
        threading.Thread(target=ask_loop, args=(port, qs, k * 7, phase, stop, count), daemon=True)
        for k in range(clients)
    ]
    t = time.perf_counter()
    for th in threads:
        th.start()
    try:
        if seconds is not None:  # the time is up (or every thread has asked its count)
            end = t + seconds
            for th in threads:
                th.join(max(0.0, end - time.perf_counter()))
            stop.set()
        for th in threads:  # the requests in flight finish (each within REQUEST_TIMEOUT)
            th.join(REQUEST_TIMEOUT + 5 if seconds is not None else None)
    finally:
        stop.set()
    phase.wall_s = time.perf_counter() - t
    return phase


@dataclass
class Ingest:
    rate: float
    batch: int = 1
    posted: int = 0
    acknowledged: list[str] = field(default_factory=list)
    already: int = 0
    errors: list[str] = field(default_factory=list)
    latencies: list[float] = field(default_factory=list)
    behind: int = 0
    wall_s: float = 0.0
    last_ack_s: float = 0.0

    def achieved(self) -> float:
        """Segments acknowledged per second: each post stands for one period of the schedule, so
        the posts due at 0, 1/rate, ..., S - 1/rate count as S seconds."""
        span = self.last_ack_s + self.batch / self.rate
        return len(self.acknowledged) / span if self.acknowledged else 0.0


def poster(port: int, segments: list[dict], ingest: Ingest, stop: threading.Event) -> None:
    """``ingest.batch`` segments per request on a fixed schedule (``ingest.rate`` segments/s); a
    late post is sent at once, never skipped (``behind`` counts posts sent more than a period late)."""
    client = Client(port)
    t0 = time.perf_counter()
    period = ingest.batch / ingest.rate
    try:
        for k in range(len(segments) // ingest.batch):
            batch = segments[k * ingest.batch : (k + 1) * ingest.batch]
            due = t0 + k * period
            now = time.perf_counter()
            if due > now:
                if stop.wait(due - now):
                    break
            elif now - due > period:
                ingest.behind += 1
            if stop.is_set():
                break
            t = time.perf_counter()
            try:
                status, body = client.post("/v1/segments", batch)
                if status == 200:
                    ingest.acknowledged.extend(body["added"])
                    ingest.last_ack_s = t - t0  # when it was sent (late posts: later than due)
                    ingest.already += len(body["already_stored"])
                else:
                    ingest.errors.append(f"HTTP {status}: {str(body)[:200]}")
            except Exception as exc:  # noqa: BLE001
                ingest.errors.append(f"{type(exc).__name__}: {exc}")
                client.close()
            ingest.latencies.append(time.perf_counter() - t)
            ingest.posted += len(batch)
    finally:
        ingest.wall_s = time.perf_counter() - t0
        client.close()


def cli_wall(argv: list[str], timeout: float) -> float:
    t = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    seconds = time.perf_counter() - t
    if done.returncode not in (0, 1):  # 1: no answer found, still a whole run
        raise SystemExit(f"{argv[1:3]} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return seconds


# ---- figures and the table ---------------------------------------------------------------------


def pct(values: list[float], q: float) -> float:
    """The q-th percentile (nearest rank) of ``values``, in ms."""
    if not values:
        return float("nan")
    s = sorted(values)
    return 1000 * s[min(len(s) - 1, max(0, math.ceil(q / 100 * len(s)) - 1))]


def row(name: str, clients: int, lat: list[float], errors: int, wall: float, traces: list[dict]) -> dict:
    """One line of the table; the percentiles are over the answered requests, ``*_all`` count each
    error as a miss (an infinite latency), as the targets do."""
    planner = [t["seconds"] for t in traces]
    misses = lat + [math.inf] * errors
    return {
        "p50_all": pct(misses, 50),
        "p99_all": pct(misses, 99),
        "name": name,
        "clients": clients,
        "requests": len(lat) + errors,
        "errors": errors,
        "p50": pct(lat, 50),
        "p95": pct(lat, 95),
        "p99": pct(lat, 99),
        "max": pct(lat, 100),
        "rps": (len(lat) + errors) / wall if wall else float("nan"),
        "planner_p50": pct(planner, 50),
        "unanswered": sum(not t["answered"] for t in traces),
    }


def error_kinds(errors: list[str]) -> dict[str, int]:
    """Errors by kind: the HTTP status and error code, or the exception's name."""
    kinds: dict[str, int] = {}
    for e in errors:
        found = re.match(r"HTTP (\d+): .*?'error': '([a-z_]+)'", e)
        kind = f"HTTP {found.group(1)} {found.group(2)}" if found else e.split(":", 1)[0]
        kinds[kind] = kinds.get(kind, 0) + 1
    return kinds


def tool_split(traces: list[dict]) -> str:
    if not traces:
        return "-"
    totals: dict[str, float] = {}
    for t in traces:
        for name, s in t["tools"].items():
            totals[name] = totals.get(name, 0.0) + s
    mean_planner = 1000 * sum(t["seconds"] for t in traces) / len(traces)
    parts = [f"{name} {1000 * s / len(traces):.0f}" for name, s in sorted(totals.items())]
    return f"planner {mean_planner:.0f} ms = " + " + ".join(parts) + " + rest"


def templates_table(phases: dict[str, tuple[list[str], list[float]]], template_of: dict[str, str]) -> None:
    """Median latency by question template (the kinds of question cost very different amounts)."""
    names = list(dict.fromkeys(template_of.values()))
    print("\np50 ms by question template (requests in brackets):\n")
    print("| template | " + " | ".join(phases) + " |")
    print("|---|" + "---|" * len(phases))
    for name in names:
        cells = []
        for asked, lat in phases.values():
            mine = [s for q, s in zip(asked, lat, strict=True) if template_of.get(q) == name]
            cells.append(f"{pct(mine, 50):.0f} ({len(mine)})")
        print(f"| {name} | " + " | ".join(cells) + " |")


def verdict(ok: bool, applicable: bool) -> str:
    return ("met" if ok else "NOT met") + ("" if applicable else " (run smaller than the target's)")


def report(
    cfg: dict, rows: list[dict], phases: dict[str, list[dict]], ingest: Ingest | None, checks: dict, cli: dict
) -> bool:
    print(
        f"\nserve benchmark: {cfg['n']:,} memories ({cfg['build']}), embedder {cfg['embedder']}, "
        f"{cfg['clients']} clients x {cfg['seconds']:g} s per phase, ingest {cfg['rate']:g} segments/s "
        f"({cfg['batch']} per request); request timeout {REQUEST_TIMEOUT:g} s, {ERROR_BACKOFF_S:g} s pause after an error; "
        f"server: {cfg['workers']} ask workers, rule planner; {os.cpu_count()} cores, load average "
        f"{cfg['load']:.2f} at start; PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', '')!r}"
    )
    print(f"{cfg['questions']} rotating questions, e.g. {cfg['example']!r}\n")
    print(
        "| POST /v1/ask | clients | requests | errors | no answer | p50 ms | p95 ms | p99 ms | max ms | req/s "
        "| planner p50 ms (server side) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['name']} | {r['clients']} | {r['requests']} | {r['errors']} | {r['unanswered']} "
            f"| {r['p50']:.1f} | {r['p95']:.1f} "
            f"| {r['p99']:.1f} | {r['max']:.1f} | {r['rps']:.1f} | {r['planner_p50']:.1f} |"
        )
    print(
        "\nwhere a request's time goes (server-side trace, mean ms per ask; the rest of the latency is "
        "queueing for the workers, evidence, route, JSON and HTTP):\n"
    )
    for name, traces in phases.items():
        print(f"- {name}: {tool_split(traces)}")
    if ingest is not None:
        post = ingest.latencies
        print(
            f"\n| ingestion (POST /v1/segments, {ingest.batch} segment(s) per request) | posted | acknowledged | errors "
            "| achieved segments/s | post p50 ms | post p99 ms | count before | count after | expected "
            "| distinct ids stored | re-post stored again |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        print(
            f"| at {ingest.rate:g} segments/s during phase 2 | {ingest.posted} | {len(ingest.acknowledged)} "
            f"| {len(ingest.errors)} | {ingest.achieved():.1f} "
            f"| {pct(post, 50):.1f} | {pct(post, 99):.1f} | {checks['before']} | {checks['after']} "
            f"| {checks['before'] + len(ingest.acknowledged)} | {checks['distinct']} of {checks['ids']} "
            f"| {checks['repost_added']} of {checks['reposted']} |"
        )
    print("\n| process (wall time, fresh interpreter) | runs | median s | min s | max s |")
    print("|---|---|---|---|---|")
    for name, values in cli.items():
        print(
            f"| {name} | {len(values)} | {statistics.median(values):.2f} | {min(values):.2f} | {max(values):.2f} |"
        )

    full = (
        cfg["n"] >= TARGET_MEMORIES and cfg["clients"] >= TARGET_CLIENTS and cfg["seconds"] >= TARGET_SECONDS
    )
    p1, p2 = rows[-2], rows[-1]

    def latency(r: dict, key: str) -> str:
        shown = f"{r[key]:.1f} ms"
        if r["errors"]:
            whole = r[f"{key}_all"]
            shown += f" over the answered; {'an error' if whole == math.inf else f'{whole:.1f} ms'} with errors as misses"
        return shown

    count_ok = checks["after"] == checks["before"] + len(ingest.acknowledged) if ingest else False
    dup_ok = (
        checks["distinct"] == checks["ids"]
        and checks["acknowledged_missing"] == 0
        and checks["repost_added"] == 0
    )
    server_s = statistics.median(cli["metamemory ask --server (warm server)"])
    rate_ok = ingest is not None and ingest.achieved() >= 0.95 * ingest.rate
    rate_full = cfg["rate"] >= TARGET_INGEST_RATE
    targets = [
        (f"phase 1 p50 <= {TARGET_P50_MS:g} ms", latency(p1, "p50"), p1["p50_all"] <= TARGET_P50_MS, full),
        (f"phase 1 p99 <= {TARGET_P99_MS:g} ms", latency(p1, "p99"), p1["p99_all"] <= TARGET_P99_MS, full),
        ("phase 1 0 errors", f"{p1['errors']} of {p1['requests']}", p1["errors"] == 0, full),
        (
            f"phase 2 (ingesting) p50 <= {TARGET_P50_MS:g} ms",
            latency(p2, "p50"),
            p2["p50_all"] <= TARGET_P50_MS,
            full and rate_full,
        ),
        (
            f"phase 2 (ingesting) p99 <= {TARGET_P99_MS:g} ms",
            latency(p2, "p99"),
            p2["p99_all"] <= TARGET_P99_MS,
            full and rate_full,
        ),
        (
            "phase 2 0 errors (asks and posts)",
            f"{p2['errors']} + {len(ingest.errors) if ingest else '?'}",
            p2["errors"] == 0 and ingest is not None and not ingest.errors,
            full and rate_full,
        ),
        (
            f"phase 2 ingests {cfg['rate']:g} segments/s",
            f"{ingest.achieved() if ingest else 0:.1f} /s",
            rate_ok,
            full and rate_full,
        ),
        (
            "count == N + acknowledged, no duplicates",
            f"{checks['after']} == {checks['before']} + {len(ingest.acknowledged) if ingest else '?'}; "
            f"{checks['ids'] - checks['distinct']} duplicate ids",
            count_ok and dup_ok,
            True,
        ),
        (
            f"ask --server <= {TARGET_ASK_SERVER_S:g} s (median of {CLI_RUNS})",
            f"{server_s:.2f} s",
            server_s <= TARGET_ASK_SERVER_S,
            True,
        ),
    ]
    print("\n| target | measured | verdict |")
    print("|---|---|---|")
    for name, measured, ok, applicable in targets:
        print(f"| {name} | {measured} | {verdict(ok, applicable)} |")
    thr = p1["rps"]
    if thr == thr and thr > 0:
        print(
            f"\nclosed loop: {cfg['clients']} clients back to back at {thr:.1f} req/s means ~{1000 * cfg['clients'] / thr:.0f} ms "
            f"per request by Little's law; a p50 of {TARGET_P50_MS:g} ms with {cfg['clients']} clients needs "
            f"~{1000 * cfg['clients'] / TARGET_P50_MS:.0f} req/s"
        )
    return all(ok for _, _, ok, _ in targets)


# ---- the run -------------------------------------------------------------------------------------


def run(args: argparse.Namespace) -> int:
    load = os.getloadavg()[0]
    tmp = None
    if args.work is None:
        tmp = tempfile.TemporaryDirectory(prefix="metamemory-serve-bench-")
        work = Path(tmp.name)
    else:
        work = Path(args.work)
        work.mkdir(parents=True, exist_ok=True)
    server: Server | None = None
    try:
        t = time.perf_counter()
        pristine, facts, reused = built_memory(work, args.memories, args.embedder)
        build = (
            f"reused from {pristine}"
            if reused
            else f"built in {time.perf_counter() - t:.0f} s, {facts['distinct_captions']} distinct captions embedded in {facts['embed_s']:.0f} s"
        )
        print(f"memory: {build}", flush=True)
        mem = work / f"run-{pristine.name}"
        shutil.rmtree(mem, ignore_errors=True)
        shutil.copytree(pristine, mem)
        pairs = questions(args.memories, args.questions)
        qs = [q for _, q in pairs]
        template_of = {q: t for t, q in pairs}

        print("reference: in-process service.ask, 1 client ...", flush=True)
        ref = run_child(
            "reference",
            {
                "memory": str(mem),
                "embedder": args.embedder,
                "questions": qs,
                "rounds": args.ref_rounds,
                "seconds": max(5.0, args.seconds / 2),
            },
            timeout=SERVER_START_TIMEOUT + args.seconds * 2 + 60,
        )
        print("reference: cold metamemory ask --memory ...", flush=True)
        cold = [
            cli_wall(
                [*cli_argv(), "ask", CLI_QUESTION, "--memory", str(mem), "--embedder", args.embedder], 300
            )
        ]

        print("starting metamemory serve ...", flush=True)
        t = time.perf_counter()
        server = Server(mem, args.embedder, work / "server.log")
        server.wait_ready(SERVER_START_TIMEOUT)
        start_s = time.perf_counter() - t
        print(f"{server.banner} (ready in {start_s:.1f} s)", flush=True)
        workers = 4
        with contextlib.closing(Client(server.port)) as c:
            status, body = c.get("/v1/status")
            assert status == 200, body
            workers = body["asks"]["workers"]
            count0 = body["count"]
        if count0 != args.memories:
            raise SystemExit(f"the server holds {count0} memories, expected {args.memories}")

        ask_phase(server.port, qs, "warm-up", 1, None, count=len(qs))  # untimed: every question once
        # the very questions the in-process reference timed, in its order (bounded: 4x its time)
        one = ask_phase(
            server.port, qs, "HTTP, 1 client", 1, 4 * sum(ref["latencies"]) + 30, count=len(ref["latencies"])
        )
        print(f"HTTP 1 client: p50 {pct(one.latencies, 50):.1f} ms", flush=True)
        server_runs = [
            cli_wall([*cli_argv(), "ask", CLI_QUESTION, "--server", server.url], 60) for _ in range(CLI_RUNS)
        ]
        print(f"phase 1: {args.clients} clients, {args.seconds:g} s ...", flush=True)
        p1 = ask_phase(
            server.port, qs, f"HTTP, {args.clients} clients, {args.seconds:g} s", args.clients, args.seconds
        )
        print(f"  p50 {pct(p1.latencies, 50):.1f} ms, {len(p1.errors)} errors", flush=True)

        print(
            f"phase 2: {args.clients} clients, {args.seconds:g} s, ingesting {args.ingest_rate:g} segments/s ...",
            flush=True,
        )
        segs = posted_segments(
            args.memories, int(args.ingest_rate * args.seconds * 1.5) + 10 * args.ingest_batch
        )
        ingest = Ingest(args.ingest_rate, args.ingest_batch)
        stop = threading.Event()  # set when the phase's time is up: the poster stops with the askers
        post_thread = threading.Thread(target=poster, args=(server.port, segs, ingest, stop), daemon=True)
        post_thread.start()
        try:
            p2 = ask_phase(
                server.port,
                qs,
                f"HTTP, {args.clients} clients, {args.seconds:g} s, + {args.ingest_rate:g} seg/s",
                args.clients,
                args.seconds,
                stop=stop,
            )
        finally:
            stop.set()
            post_thread.join(REQUEST_TIMEOUT + 5)
        print(
            f"  p50 {pct(p2.latencies, 50):.1f} ms, {len(p2.errors)} errors, {len(ingest.acknowledged)} acknowledged",
            flush=True,
        )

        with contextlib.closing(Client(server.port)) as c:
            reposted = segs[: min(10, ingest.posted)]
            status, body = c.post("/v1/segments", reposted) if reposted else (200, {"added": []})
            assert status == 200, body
            repost_added = len(body["added"])
            status, body = c.get("/v1/status")
            assert status == 200, body
            count1 = body["count"]
        server.stop()
        server = None
        verify = run_child(
            "verify",
            {"memory": str(mem), "embedder": args.embedder, "acknowledged": ingest.acknowledged},
            timeout=300,
        )
        checks = {
            "before": count0,
            "after": count1,
            "reposted": len(reposted),
            "repost_added": repost_added,
            **verify,
        }
        if verify["count"] != count1:
            print(
                f"note: after the server stopped the store counts {verify['count']}, the server said {count1}"
            )

        ref_traces = ref["traces"]
        rows = [
            row(
                "reference: in process, service.ask",
                1,
                ref["latencies"],
                0,
                sum(ref["latencies"]),
                ref_traces,
            ),
            row(one.name, 1, one.latencies, len(one.errors), one.wall_s, one.traces),
            row(p1.name, args.clients, p1.latencies, len(p1.errors), p1.wall_s, p1.traces),
            row(p2.name, args.clients, p2.latencies, len(p2.errors), p2.wall_s, p2.traces),
        ]
        for name, errors in ((p1.name, p1.errors), (p2.name, p2.errors), ("posting", ingest.errors)):
            for kind, n in error_kinds(errors).items():
                print(f"errors in {name}: {n} x {kind}")
        cfg = {
            "n": args.memories,
            "build": build,
            "embedder": args.embedder,
            "clients": args.clients,
            "seconds": args.seconds,
            "rate": args.ingest_rate,
            "batch": args.ingest_batch,
            "workers": workers,
            "load": load,
            "questions": len(qs),
            "example": qs[4 % len(qs)],
        }
        cli = {
            "metamemory ask --server (warm server)": server_runs,
            "reference: metamemory ask --memory (cold, local)": cold,
        }
        phases = {
            "reference (in process)": ref_traces,
            one.name: one.traces,
            p1.name: p1.traces,
            p2.name: p2.traces,
        }
        print(
            f"\nserver ready {start_s:.1f} s after its start; in-process service opened in {ref['open_s']:.1f} s"
        )
        by_template = {
            "in process": (ref["questions"], ref["latencies"]),
            "HTTP, 1 client": (one.asked, one.latencies),
            "phase 1": (p1.asked, p1.latencies),
            "phase 2": (p2.asked, p2.latencies),
        }
        ok = report(cfg, rows, phases, ingest, checks, cli)
        templates_table(by_template, template_of)
        return 0 if ok else 1
    finally:
        if server is not None:
            server.stop()
        if tmp is not None:
            tmp.cleanup()


def main(argv: list[str] | None = None) -> int:
    global REQUEST_TIMEOUT
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--memories", type=int, help="memories in the served memory (default 100000; --quick 2000)"
    )
    p.add_argument("--clients", type=int, help="concurrent HTTP clients (default 20; --quick 5)")
    p.add_argument("--seconds", type=float, help="seconds per load phase (default 60; --quick 5)")
    p.add_argument(
        "--ingest-rate",
        type=float,
        default=TARGET_INGEST_RATE,
        help="segments/s posted in phase 2 (default 10)",
    )
    p.add_argument(
        "--embedder",
        default=DEFAULT_EMBEDDER,
        help=f"embedder of the memory and the server (default {DEFAULT_EMBEDDER})",
    )
    p.add_argument(
        "--work", help="folder for the built memory, reused when already built there (default: a temp dir)"
    )
    p.add_argument(
        "--questions", type=int, help="distinct questions in the rotation (default 32; --quick 16)"
    )
    p.add_argument(
        "--ref-rounds", type=int, help="timed rounds of the questions with one client (default 3; --quick 1)"
    )
    p.add_argument(
        "--time-limit", type=float, help="hard limit on the whole run, seconds (default 1800; --quick 150)"
    )
    p.add_argument(
        "--ingest-batch", type=int, default=1, help="segments per POST /v1/segments in phase 2 (default 1)"
    )
    p.add_argument(
        "--request-timeout",
        type=float,
        default=REQUEST_TIMEOUT,
        help=f"seconds a request may take before it counts as an error (default {REQUEST_TIMEOUT:g})",
    )
    p.add_argument("--quick", action="store_true", help="smoke run: 2000 memories, 5 clients, 5 s phases")
    p.add_argument("--child", choices=("reference", "verify"), help=argparse.SUPPRESS)
    p.add_argument("--child-input", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        payload = json.loads(Path(args.child_input).read_text())
        if args.child == "reference":
            out = child_reference(
                payload["memory"],
                payload["embedder"],
                payload["questions"],
                payload["rounds"],
                payload["seconds"],
            )
        else:
            out = child_verify(payload["memory"], payload["embedder"], payload["acknowledged"])
        print(json.dumps(out))
        return 0
    full = {
        "memories": TARGET_MEMORIES,
        "clients": TARGET_CLIENTS,
        "seconds": TARGET_SECONDS,
        "questions": 32,
        "ref_rounds": 3,
    }
    quick = {"memories": 2000, "clients": 5, "seconds": 5.0, "questions": 16, "ref_rounds": 1}
    for name, value in (quick if args.quick else full).items():
        if getattr(args, name) is None:
            setattr(args, name, value)
    if (
        args.memories < 100
        or args.clients < 1
        or args.seconds <= 0
        or args.ingest_rate <= 0
        or args.questions < 8
    ):
        p.error("need --memories >= 100, --clients >= 1, --seconds > 0, --ingest-rate > 0, --questions >= 8")
    if args.ingest_batch < 1 or args.request_timeout <= 0:
        p.error("need --ingest-batch >= 1 and --request-timeout > 0")
    REQUEST_TIMEOUT = args.request_timeout
    limit = args.time_limit or (150.0 if args.quick else 1800.0)

    def expired(signum: int, frame: Any) -> None:
        raise BenchTimeout(f"the benchmark ran past --time-limit {limit:g} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, limit)
    try:
        return run(args)
    except BenchTimeout as exc:
        print(f"stopped: {exc}", file=sys.stderr)
        return 2
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


if __name__ == "__main__":
    sys.exit(main())
