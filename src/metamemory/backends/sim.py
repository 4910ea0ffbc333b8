"""A SIMULATED perception backend (``--vlm sim``): it reads ground truth, not pixels.

For recordings made by the simulated campus (:mod:`metamemory.sim`), every recording directory
holds ``world.json`` (rooms, objects, signs) and ``visibility.jsonl`` (for each frame, the place
and the objects and signs in view). :class:`SimulatedVLM` answers the three VLM tasks from those
files, with controlled, seeded imperfections, so that the whole pipeline can be run and evaluated
without a real model:

- ``caption`` lists what was in view during the segment but *drops* objects, far and small ones
  more often than near and big ones (the detail real captions lose);
- ``verify`` checks a target against the full visibility (what keeping raw images buys) and
  errs with probability ``verify_error``;
- ``read_map`` picks the candidate a careful map reader would, and the second best with
  probability ``map_noise``.

Drop model. For the objects visible in a segment (each at its minimum distance ``d`` over the
segment's frames, with size ``s`` metres)::

    z = 0.5 * min(d / view_range, 1) + 0.5 / (1 + s / 0.5)     # 0 = near and big, 1 = far and tiny
    w = 0.25 + z
    p = clip(drop_rate * w / mean(w over the segment's objects), 0, 0.95)

so the mean drop probability over a segment's objects equals ``drop_rate`` (less what the 0.95
cap removes), and within a segment far and small objects go first. Every random draw is derived
from ``(seed, segment or record id, ...)``: the same settings give the same captions.

Options (``resolve("vlm", "sim", **options)``; unknown options are ignored so the build can pass
its usual ones): ``recordings`` (recording directories, or a mapping recording id -> directory),
``world_dir`` (one directory), ``drop_rate`` (0.3), ``verify_error`` (0.05), ``map_noise`` (0.1),
``seed`` (0), ``view_range`` (10 m). The model string may carry the numeric ones:
``sim:drop=0.4,verify=0.1,noise=0.2,seed=3``; keyword options win over the model string.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import threading
import time
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import BackendError, RecordingError
from .base import VLM, CaptionRequest, MapChoice, Verification
from .registry import register

if TYPE_CHECKING:
    import numpy as np
    from PIL.Image import Image

    from ..types import MemoryRecord

WORLD_FILE = "world.json"
VISIBILITY_FILE = "visibility.jsonl"

_DEFAULTS = {"drop_rate": 0.3, "verify_error": 0.05, "map_noise": 0.1, "seed": 0, "view_range": 10.0}
_MODEL_KEYS = {
    "drop": "drop_rate",
    "drop_rate": "drop_rate",
    "verify": "verify_error",
    "verify_error": "verify_error",
    "noise": "map_noise",
    "map_noise": "map_noise",
    "seed": "seed",
    "range": "view_range",
    "view_range": "view_range",
}
_MAX_DROP = 0.95
_TIME_EPS = 1e-6
_NEAREST_FRAME_S = 1.0  # a window without frames borrows one at most this far off


def stable_random(*parts: object) -> float:
    """A uniform number in [0, 1) fixed by ``parts`` (stable across processes, unlike ``hash``)."""
    digest = hashlib.sha256("\x1f".join(map(str, parts)).encode("utf-8")).digest()
    return int.from_bytes(digest[:8], "big") / 2.0**64


# ---------------------------------------------------------------------------------------------
# words: kinds, colours, synonyms

COLOURS = frozenset(
    [
        "red",
        "green",
        "blue",
        "yellow",
        "white",
        "black",
        "grey",
        "orange",
        "purple",
        "pink",
        "brown",
        "beige",
        "silver",
        "gold",
        "cyan",
        "magenta",
        "teal",
        "navy",
        "maroon",
        "violet",
        "tan",
        "cream",
        "turquoise",
    ]
)
_COLOUR_ALIASES = {"gray": "grey", "golden": "gold"}

# each group is one concept; any phrase of a group names every kind in it
_SYNONYM_GROUPS = (
    (
        "trash bin",
        "trash can",
        "bin",
        "garbage can",
        "garbage bin",
        "garbage",
        "trash",
        "waste bin",
        "wastebasket",
        "waste basket",
        "rubbish bin",
        "dustbin",
        "litter bin",
        "recycling bin",
    ),
    ("sofa", "couch", "settee"),
    ("cup", "mug"),
    ("cabinet", "cupboard"),
    ("shelf", "bookshelf", "bookcase"),
    ("box", "carton", "cardboard box"),
    ("plant", "potted plant", "houseplant", "pot plant"),
    ("bicycle", "bike"),
    ("car", "automobile"),
    ("television", "tv"),
    ("fridge", "refrigerator"),
    ("vending machine", "snack machine", "drinks machine"),
    ("water dispenser", "water cooler", "water fountain", "drinking fountain"),
    ("fire extinguisher", "extinguisher"),
    ("cone", "traffic cone"),
    ("soccer ball", "football"),
    ("atm", "cash machine", "cashpoint", "cash dispenser", "bank machine"),
    ("microwave", "microwave oven"),
    ("bus stop", "bus shelter"),
    ("first aid kit", "medkit", "medical kit"),
    ("keycard", "key card", "access card"),
    ("chess table", "chessboard", "chess board"),
    ("rubber duck", "duckie", "rubber duckie"),
)
# modifiers that do not change what a thing is: a "plastic chair" is a chair, a "chess table" is not
_ADJECTIVES = frozenset(
    [
        "plastic",
        "wooden",
        "wood",
        "metal",
        "metallic",
        "steel",
        "small",
        "big",
        "large",
        "tall",
        "short",
        "little",
        "old",
        "new",
        "round",
        "square",
        "leather",
        "ceramic",
        "soft",
        "comfortable",
        "empty",
        "full",
        "dark",
        "light",
        "bright",
        "open",
        "closed",
        "tiny",
        "huge",
        "long",
        "low",
        "high",
        "paper",
        "shiny",
        "clean",
        "dirty",
    ]
)
_STOP = frozenset(["a", "an", "the", "some", "any", "this", "that", "my", "our", "your", "its", "one"])
_BREAKS = frozenset(
    [
        "near",
        "on",
        "in",
        "at",
        "by",
        "next",
        "beside",
        "behind",
        "under",
        "over",
        "from",
        "to",
        "with",
        "of",
        "that",
        "which",
        "where",
        "around",
        "close",
        "inside",
        "outside",
        "between",
    ]
)


def _singular(word: str) -> str:
    if len(word) <= 3 or word.endswith(("ss", "us", "is")):
        return word
    if word.endswith("ves") and word[:-3].endswith(("shel", "lea", "hal")):  # (book)shelves, leaves
        return word[:-3] + "f"
    if word.endswith("ies"):
        return word[:-3] + "y"
    if word.endswith(("ches", "shes", "xes", "sses", "zes")):
        return word[:-2]
    if word.endswith("s"):
        return word[:-1]
    return word


_PUNCT = frozenset(",.;:!?")


def tokens(text: str, punctuation: bool = False) -> list[str]:
    """Lower-case singular word tokens (``"Trash-cans!"`` -> ``["trash", "can"]``)."""
    pattern = r"[a-z0-9]+|[,.;:!?]" if punctuation else r"[a-z0-9]+"
    return [_singular(_COLOUR_ALIASES.get(w, w)) for w in re.findall(pattern, text.lower())]


def _phrase(kind: str) -> tuple[str, ...]:
    return tuple(tokens(kind.replace("_", " ")))


_GROUP_OF: dict[tuple[str, ...], int] = {}
for _i, _group in enumerate(_SYNONYM_GROUPS):
    for _p in _group:
        _GROUP_OF.setdefault(_phrase(_p), _i)


def kind_phrases(kind: str) -> set[tuple[str, ...]]:
    """The kind and its synonyms, as token tuples (``"trash can"`` -> bin, trash bin, garbage...)."""
    own = _phrase(kind)
    group = _GROUP_OF.get(own)
    if group is None:
        return {own} if own else set()
    return {own} | {_phrase(p) for p in _SYNONYM_GROUPS[group]}


@dataclass(frozen=True)
class Target:
    """What a verification asks for: a colour (or None) and the noun phrase naming the kind."""

    colour: str | None
    core: tuple[str, ...]

    @classmethod
    def parse(cls, text: str) -> Target:
        words: list[str] = []
        for w in tokens(text):
            if w in _BREAKS and words:  # "red cup near the sink" -> "red cup"
                break
            if w not in _STOP and w not in _COUNT_WORDS:
                words.append(w)
        colour = next((w for w in words if w in COLOURS), None)
        return cls(colour, tuple(w for w in words if w not in COLOURS))

    def names_kind(self, kind: str) -> bool:
        """True when the target's noun phrase names ``kind`` (synonyms; generic or specific)."""
        if not self.core:
            return False
        # "chair" names an office chair and "plastic chair" a chair, but "chess table" no table
        for p in kind_phrases(kind):
            if p[-len(self.core) :] == self.core:
                return True
            if self.core[-len(p) :] == p and set(self.core[: -len(p)]) <= _ADJECTIVES:
                return True
        return False

    def matches(self, kind: str, colour: str | None) -> bool:
        if not self.names_kind(kind):
            return False
        return self.colour is None or (colour is not None and _norm_colour(colour) == self.colour)

    def in_text(self, text: str) -> bool:
        """Does ``text`` mention the target: its kind (or a synonym), with its colour if it names one?

        When the target's modifiers are mere adjectives its head noun also counts, if nothing but
        colours or articles precede it in the text ("a red chair" mentions a "plastic chair"; "a
        vending machine" is no "coffee machine").
        """
        if not self.core:
            return False
        words = tokens(text, punctuation=True)
        full = kind_phrases(" ".join(self.core))
        plain = len(self.core) > 1 and set(self.core[:-1]) <= _ADJECTIVES
        heads = kind_phrases(self.core[-1]) - full if plain else set()
        for phrases, loose in ((full, False), (heads, True)):
            for p in phrases:
                for i in range(len(words) - len(p) + 1):
                    if tuple(words[i : i + len(p)]) != p:
                        continue
                    before = words[i - 1] if i > 0 else ""
                    if loose and before and before not in _STOP | COLOURS | _PUNCT | _COUNT_WORDS:
                        continue
                    if self.colour is None or self._coloured(words, i):
                        return True
        return False

    def _coloured(self, words: list[str], i: int) -> bool:
        """Is the word at ``i`` directly modified by the target's colour ("a red plastic chair")?"""
        for j in range(i - 1, max(-1, i - 4), -1):
            w = words[j]
            if w == self.colour:
                return True
            if w in _PUNCT or w in {"and", "or", "with", "a", "an", "the"}:
                return False
        return False


_COUNT_WORDS = frozenset(["two", "three", "four", "five", "six", "seven", "eight", "nine", "several", "many"])


def _norm_colour(colour: str) -> str | None:
    words = [w for w in tokens(colour) if w in COLOURS]
    return words[-1] if words else None


# ---------------------------------------------------------------------------------------------
# one simulated recording: world + per-frame visibility, loaded lazily


@dataclass
class SeenObject:
    id: str
    kind: str
    colour: str | None
    size: float
    distance: float


def names_in(target: str, texts: list[str], whole: bool = False) -> bool:
    """Does ``target`` ask for a named sign or place ("the Library", "the sign that reads Room 423")?

    Only name-like targets count (a capitalised word, a digit or a quote), so "blue chair" never
    matches by words alone. With ``whole`` each text is one name (a sign's text, a room name) whose
    words must all be in the target; otherwise (a caption) all the target's content words must be in it.
    """
    if not (re.search(r"[0-9'\"]", target) or any(w[:1].isupper() for w in target.split())):
        return False
    wanted = {w for w in tokens(target) if w not in _STOP and len(w) > 1}
    if not wanted:
        return False
    if whole:
        return any((name := set(tokens(t))) and name <= wanted for t in texts if t)
    return any(wanted <= set(tokens(t)) for t in texts)


@dataclass
class Observation:
    """What the simulated camera saw during a time window (before any dropping)."""

    place: str | None
    place_type: str | None
    signs: list[str] = field(default_factory=list)
    objects: list[SeenObject] = field(default_factory=list)


class SimRecording:
    """``world.json`` + ``visibility.jsonl`` of one recording directory, loaded on first use."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()
        self._loaded = False
        self.objects: dict[str, dict[str, Any]] = {}
        self.room_types: dict[str, str] = {}
        self.times: np.ndarray | None = None
        self.frames: list[dict[str, Any]] = []

    def load(self) -> None:
        with self._lock:
            if self._loaded:
                return
            self._load()
            self._loaded = True

    def _load(self) -> None:
        import numpy as np

        world_path = self.path / WORLD_FILE
        vis_path = self.path / VISIBILITY_FILE
        for p in (world_path, vis_path):
            if not p.is_file():
                raise RecordingError(
                    f"{p} is missing: the sim VLM needs a simulated recording "
                    f"({WORLD_FILE} + {VISIBILITY_FILE}, written by metamemory.sim); "
                    "use a real VLM for other recordings"
                )
        try:
            world = json.loads(world_path.read_text(encoding="utf-8"))
            self.objects = {str(o["id"]): o for o in world.get("objects", [])}
            self.room_types = {str(r["name"]): str(r.get("type") or "") for r in world.get("rooms", [])}
        except (OSError, json.JSONDecodeError, KeyError, TypeError, AttributeError) as exc:
            raise RecordingError(f"{world_path} is not a valid world file ({exc!r}); re-record it") from exc
        frames: list[dict[str, Any]] = []
        with vis_path.open(encoding="utf-8") as fh:
            for lineno, line in enumerate(fh, 1):
                if not line.strip():
                    continue
                try:
                    item = json.loads(line)
                    item["timestamp"] = float(item["timestamp"])
                    for v in item.get("visible", []):
                        if str(v["id"]) not in self.objects:
                            raise KeyError(f"object {v['id']!r} is not in {WORLD_FILE}")
                        v["distance"] = float(v["distance"])
                except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
                    raise RecordingError(
                        f"{vis_path}:{lineno}: bad visibility line ({exc}); re-record it"
                    ) from exc
                frames.append(item)
        frames.sort(key=lambda f: f["timestamp"])
        self.frames = frames
        self.times = np.array([f["timestamp"] for f in frames], dtype=np.float64)

    def frames_between(self, start: float, end: float) -> list[dict[str, Any]]:
        """Frames with ``start <= t <= end``; the nearest frame if none falls inside but one is close."""
        import numpy as np

        self.load()
        assert self.times is not None
        lo = int(np.searchsorted(self.times, start - _TIME_EPS, side="left"))
        hi = int(np.searchsorted(self.times, end + _TIME_EPS, side="right"))
        if hi > lo:
            return self.frames[lo:hi]
        if len(self.frames):
            i = int(np.argmin(np.abs(self.times - 0.5 * (start + end))))
            if min(abs(self.times[i] - start), abs(self.times[i] - end)) <= _NEAREST_FRAME_S:
                return [self.frames[i]]
        span = f"[{self.times[0]:.3f}, {self.times[-1]:.3f}]" if len(self.frames) else "no frames"
        raise RecordingError(
            f"{self.path / VISIBILITY_FILE} has no frame near t=[{start:.3f}, {end:.3f}] (it spans {span}); "
            "the sim VLM must be given the simulated recording these segments come from"
        )

    def count_between(self, start: float, end: float) -> int:
        import numpy as np

        self.load()
        assert self.times is not None
        lo = int(np.searchsorted(self.times, start - _TIME_EPS, side="left"))
        hi = int(np.searchsorted(self.times, end + _TIME_EPS, side="right"))
        return hi - lo

    def observe(self, start: float, end: float) -> Observation:
        frames = self.frames_between(start, end)
        places = Counter(f.get("place") for f in frames if f.get("place"))
        place = places.most_common(1)[0][0] if places else None
        signs: list[str] = []
        nearest: dict[str, float] = {}
        for f in frames:
            for s in f.get("signs", []):
                if s not in signs:
                    signs.append(str(s))
            for v in f.get("visible", []):
                oid = str(v["id"])
                nearest[oid] = min(nearest.get(oid, math.inf), v["distance"])
        objects = []
        for oid, dist in sorted(nearest.items(), key=lambda kv: (kv[1], kv[0])):
            o = self.objects[oid]
            objects.append(
                SeenObject(oid, str(o["kind"]), o.get("color") or None, float(o.get("size") or 0.5), dist)
            )
        return Observation(place, self.room_types.get(place) if place else None, signs, objects)


# ---------------------------------------------------------------------------------------------
# caption composition


def _display(kind: str) -> str:
    kind = kind.replace("_", " ").strip()
    return {"atm": "ATM", "tv": "TV"}.get(kind.lower(), kind)


def _plural(noun: str) -> str:
    head, _, last = noun.rpartition(" ")
    if last.endswith(("s", "x", "ch", "sh", "z")):
        last += "es"
    elif last.endswith("y") and last[-2:-1] not in set("aeiou"):
        last = last[:-1] + "ies"
    elif last.endswith(("shelf", "leaf", "half")):
        last = last[:-1] + "ves"
    else:
        last += "s"
    return f"{head} {last}" if head else last


def article(phrase: str) -> str:
    return ("an " if phrase[:1].lower() in "aeiou" else "a ") + phrase


_NUMBERS = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight", 9: "nine"}


def list_objects(objects: Sequence[SeenObject]) -> str:
    """``"a red chair, two blue trash bins and a sofa"`` (grouped by colour and kind, in order)."""
    groups: dict[tuple[str, str | None], int] = {}
    for o in objects:
        key = (_display(o.kind), o.colour)
        groups[key] = groups.get(key, 0) + 1
    parts = []
    for (kind, colour), n in groups.items():
        noun = f"{colour} {kind}" if colour else kind
        parts.append(article(noun) if n == 1 else f"{_NUMBERS.get(n, str(n))} {_plural(noun)}")
    if len(parts) <= 1:
        return "".join(parts)
    return ", ".join(parts[:-1]) + " and " + parts[-1]


def describe_place(name: str | None, kind: str | None) -> str:
    """``"a corridor"`` for a generic place, ``"the Library reading room"`` for a named one."""
    if not name:
        return article(kind) if kind else "an open area"
    kind = (kind or "").strip()
    low, klow = name.lower(), kind.lower()
    if not kind:
        return f"the {name}"
    if low == klow or re.fullmatch(re.escape(klow) + r"[\s_-]*[0-9a-z]{0,3}", low):
        return article(kind)  # "corridor 2" is just a corridor to a viewer
    if klow in low:
        return f"the {name}"
    return f"the {name} {kind}"


_CAPTION_TEMPLATES = (
    "The camera moves through {place}. {signs}I can see {objects}.",
    "This is {place}. {signs}Visible: {objects}.",
    "A view of {place} with {objects}. {signs}",
    "Walking through {place}; {objects} {be} in view. {signs}",
    "{Place}. {signs}There {be} {objects} here.",
    "Inside {place}, {objects} {be} visible. {signs}",
)
_EMPTY_TEMPLATES = (
    "The camera moves through {place}. {signs}Nothing else stands out.",
    "A view of {place} with nothing notable in sight. {signs}",
    "{Place}, mostly empty. {signs}",
)
_SIGN_TEMPLATES = ("A sign reads '{text}'. ", "There is a sign saying '{text}'. ", "A sign: '{text}'. ")


def compose_caption(obs: Observation, objects: Sequence[SeenObject], key: str) -> str:
    """A VLM-like caption of ``objects`` seen in ``obs``; the wording is chosen by ``key``."""
    place = describe_place(obs.place, obs.place_type)
    signs = "".join(
        _SIGN_TEMPLATES[int(stable_random(key, "sign", s) * len(_SIGN_TEMPLATES))].format(text=s)
        for s in obs.signs
    )
    templates = _CAPTION_TEMPLATES if objects else _EMPTY_TEMPLATES
    template = templates[int(stable_random(key, "template") * len(templates))]
    many = len(objects) > 1
    text = template.format(
        place=place,
        Place=place[:1].upper() + place[1:],
        signs=signs,
        objects=list_objects(objects),
        be="are" if many else "is",
    )
    return re.sub(r"\s+", " ", text).strip()


# ---------------------------------------------------------------------------------------------
# map reading

_DIRS = {"north": (0, 1), "south": (0, -1), "east": (1, 0), "west": (-1, 0)}
_DIR_WORD = r"(?:north|south)[- ]?(?:east|west)|north|south|east|west"
_DIR_QUESTION = re.compile(
    rf"\b({_DIR_WORD})(?:ern)?\s+(?:of|side|from)\b|\b(?:to|on|at)\s+the\s+({_DIR_WORD})\b(?!(?-i:\s+[A-Z]))"
    rf"|\b(?:go|head|walk|going|heading)\s+({_DIR_WORD})\b",
    re.IGNORECASE,
)
_ROUTE_QUESTION = re.compile(
    r"\b(on\s+(?:the|my|our|your)\s+way|route|between|along\s+the\s+(?:way|path)|on\s+the\s+path"
    r"|going\s+from|way\s+(?:to|from)|from\s+.+\s+to\s+)",
    re.IGNORECASE,
)
_ABBREV = {"n": "north", "s": "south", "e": "east", "w": "west"}


def _dir_components(text: str) -> set[str]:
    text = text.strip().lower()
    if text in {"n", "s", "e", "w", "ne", "nw", "se", "sw"}:
        return {_ABBREV[c] for c in text}
    return set(re.findall(r"north|south|east|west", text))


def question_kind(question: str) -> tuple[str, set[str]]:
    """``("direction", {"west"})``, ``("route", set())`` or ``("nearest", set())``."""
    m = _DIR_QUESTION.search(question)
    if m:
        return "direction", _dir_components(next(g for g in m.groups() if g))
    if _ROUTE_QUESTION.search(question):
        return "route", set()
    return "nearest", set()


def _num(value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return math.inf
    return v if math.isfinite(v) else math.inf


def _direction_matches(candidate: Mapping[str, Any], wanted: set[str]) -> bool:
    if candidate.get("direction"):
        return wanted <= _dir_components(str(candidate["direction"]))
    bearing = _num(candidate.get("bearing_from_start"))
    if math.isinf(bearing):
        return False
    # bearing: compass degrees as the MI tool reports them (0 = north = +y, 90 = east = +x)
    dx = sum(_DIRS[d][0] for d in wanted)
    dy = sum(_DIRS[d][1] for d in wanted)
    want = math.degrees(math.atan2(dx, dy)) % 360.0
    diff = abs((bearing - want + 180.0) % 360.0 - 180.0)
    return diff <= 45.0


def rank_candidates(question: str, candidates: Sequence[Mapping[str, Any]]) -> tuple[str, list[int]]:
    """Order candidates best first, as a careful reader of the map would; returns (kind, order)."""
    kind, wanted = question_kind(question)
    idx = list(range(len(candidates)))

    def fallback(i: int) -> tuple[float, float]:
        return (-_num(candidates[i].get("score")) if "score" in candidates[i] else 0.0, i)

    if kind == "route":
        key = lambda i: (  # noqa: E731
            _num(candidates[i].get("detour")),
            _num(candidates[i].get("distance_to_path")),
            _num(candidates[i].get("distance_from_start")),
            *fallback(i),
        )
    elif kind == "direction":
        key = lambda i: (  # noqa: E731
            0 if _direction_matches(candidates[i], wanted) else 1,
            _num(candidates[i].get("distance_from_start")),
            *fallback(i),
        )
    else:
        key = lambda i: (_num(candidates[i].get("distance_from_start")), *fallback(i))  # noqa: E731
    return kind, sorted(idx, key=key)


def _reason(kind: str, wanted: set[str], c: Mapping[str, Any]) -> str:
    label = c["label"]
    if kind == "route" and not math.isinf(_num(c.get("detour"))):
        return f"{label} adds the least detour ({_num(c['detour']):.1f} m) to the drawn route."
    if kind == "direction":
        side = "-".join(sorted(wanted, key=["north", "south", "east", "west"].index))
        return f"{label} is the nearest candidate on the {side} side of the start."
    if not math.isinf(_num(c.get("distance_from_start"))):
        return f"{label} is the closest to the start ({_num(c['distance_from_start']):.1f} m)."
    return f"{label} fits the question best."


# ---------------------------------------------------------------------------------------------
# the backend


def _parse_model(model: str) -> dict[str, float]:
    values: dict[str, float] = {}
    if model.startswith("sim:"):  # tolerate the full spec given as the model
        model = model[4:]
    for part in filter(None, (p.strip() for p in re.split(r"[,;]", model))):
        key, eq, raw = part.partition("=")
        name = _MODEL_KEYS.get(key.strip().lower())
        if not eq or name is None:
            raise BackendError(
                f"sim VLM: cannot read {part!r} in model {model!r}; use e.g. "
                "sim:drop=0.4,verify=0.05,noise=0.1,seed=0"
            )
        try:
            values[name] = float(raw)
        except ValueError as exc:
            raise BackendError(f"sim VLM: {key} must be a number, got {raw!r} in {model!r}") from exc
    return values


class SimulatedVLM(VLM):
    """SIMULATED perception: captions, verifies and reads maps from ground truth, not pixels.

    Only for recordings of the simulated campus (``world.json`` + ``visibility.jsonl``);
    see the module docstring for the drop model and the options.
    """

    provider = "sim"

    def __init__(
        self,
        model: str = "",
        *,
        recordings: Sequence[str | Path] | Mapping[str, str | Path] | None = None,
        world_dir: str | Path | None = None,
        drop_rate: float | None = None,
        verify_error: float | None = None,
        map_noise: float | None = None,
        seed: int | None = None,
        view_range: float | None = None,
        **_ignored: Any,
    ) -> None:
        super().__init__(model)
        params = dict(_DEFAULTS) | _parse_model(model)
        given = {
            "drop_rate": drop_rate,
            "verify_error": verify_error,
            "map_noise": map_noise,
            "seed": seed,
            "view_range": view_range,
        }
        params |= {k: v for k, v in given.items() if v is not None}
        for k in ("drop_rate", "verify_error", "map_noise"):
            if not 0.0 <= float(params[k]) <= 1.0:
                raise BackendError(f"sim VLM: {k} must be in [0, 1], got {params[k]}")
        if float(params["view_range"]) <= 0:
            raise BackendError(f"sim VLM: view_range must be positive, got {params['view_range']}")
        self.drop_rate = float(params["drop_rate"])
        self.verify_error = float(params["verify_error"])
        self.map_noise = float(params["map_noise"])
        self.seed = int(params["seed"])
        self.view_range = float(params["view_range"])

        self._by_id: dict[str, SimRecording] = {}
        self._recordings: list[SimRecording] = []
        if isinstance(recordings, Mapping):
            for rid, path in recordings.items():
                rec = SimRecording(Path(path))
                self._by_id[str(rid)] = rec
                self._recordings.append(rec)
        elif recordings is not None:
            if isinstance(recordings, str | Path):
                recordings = [recordings]
            self._recordings = [SimRecording(Path(p)) for p in recordings]
        if world_dir is not None:
            self._recordings.append(SimRecording(Path(world_dir)))

    # ---- which recording a segment or record belongs to --------------------------------------

    def _recording(self, recording_id: str, start: float, end: float) -> SimRecording:
        if recording_id in self._by_id:
            return self._by_id[recording_id]
        if not self._recordings:
            raise BackendError(
                "the sim VLM has no simulated recording to read ground truth from; pass "
                "recordings=[DIR] (a directory with world.json and visibility.jsonl)"
            )
        if len(self._recordings) == 1:
            return self._recordings[0]
        # several: the one named like the recording id, else the one with frames at these times
        named = [r for r in self._recordings if recording_id and r.path.name and r.path.name in recording_id]
        pool = named or self._recordings
        return max(pool, key=lambda r: r.count_between(start, end))

    def observation(self, recording_id: str, start: float, end: float) -> Observation:
        """Everything in view between ``start`` and ``end`` (no dropping)."""
        return self._recording(recording_id, start, end).observe(start, end)

    def kept_objects(self, obs: Observation, key: str) -> list[SeenObject]:
        """The objects a caption keyed ``key`` mentions, after the distance/size-dependent drop."""
        if not obs.objects or self.drop_rate <= 0:
            return list(obs.objects)
        weights = []
        for o in obs.objects:
            z = 0.5 * min(o.distance / self.view_range, 1.0) + 0.5 / (1.0 + max(o.size, 0.0) / 0.5)
            weights.append(0.25 + z)
        mean = sum(weights) / len(weights)
        kept = []
        for o, w in zip(obs.objects, weights, strict=True):
            p = min(max(self.drop_rate * w / mean, 0.0), _MAX_DROP)
            if stable_random(self.seed, "drop", key, o.id) >= p:
                kept.append(o)
        return kept

    # ---- the three tasks ---------------------------------------------------------------------

    def caption(self, request: CaptionRequest) -> str:
        t0 = time.perf_counter()
        recording_id = request.segment_id.rsplit("-", 1)[0]
        obs = self.observation(recording_id, request.start_time, request.end_time)
        key = f"{self.seed}:{request.segment_id}"
        text = compose_caption(obs, self.kept_objects(obs, key), key)
        self.usage.add(seconds=time.perf_counter() - t0)
        return text

    def verify(self, image: Image | None, record: MemoryRecord, target: str) -> Verification:
        t0 = time.perf_counter()
        wanted = Target.parse(target)
        if image is None:
            # no raw image: all a model could do is read the stored caption
            present = wanted.in_text(record.caption) or names_in(target, [record.caption])
            refined = record.caption
        else:
            obs = self.observation(record.recording_id, record.start_time, record.end_time)
            present = any(wanted.matches(o.kind, o.colour) for o in obs.objects)
            # a place or sign asked for by name ("the Library", "the sign that reads Room 423")
            present = present or names_in(
                target, [*obs.signs, *([obs.place] if obs.place else [])], whole=True
            )
            refined = compose_caption(obs, obs.objects, f"{self.seed}:verify:{record.id}")
        if stable_random(self.seed, "verify", record.id, target) < self.verify_error:
            present = not present
        self.usage.add(seconds=time.perf_counter() - t0)
        return Verification(present=present, caption=refined)

    def read_map(self, image: Image, question: str, candidates: list[dict[str, Any]]) -> MapChoice:
        t0 = time.perf_counter()
        if not candidates:
            raise BackendError("sim VLM: read_map was called with no candidates; nothing to choose")
        kind, order = rank_candidates(question, candidates)
        pick = order[0]
        labels = ",".join(sorted(str(c["label"]) for c in candidates))
        if len(order) > 1 and stable_random(self.seed, "map", question, labels) < self.map_noise:
            pick = order[1]
        chosen = candidates[pick]
        _, wanted = question_kind(question)
        self.usage.add(seconds=time.perf_counter() - t0)
        return MapChoice(label=str(chosen["label"]), reasoning=_reason(kind, wanted, chosen))


register("vlm", "sim")(SimulatedVLM)
