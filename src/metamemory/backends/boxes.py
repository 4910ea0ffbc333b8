"""A target's box in one frame, as a grounding VLM reports it (normalised image coordinates)."""

from __future__ import annotations

import bisect
import json
import math
import re
from dataclasses import dataclass
from typing import Any

from .. import jsonio
from ..errors import MalformedReplyError
from ..quoting import clip


@dataclass(frozen=True)
class Box:
    """Axis-aligned box in normalised coordinates of its frame: x right, y down, both in [0, 1],
    ``x0 <= x1`` and ``y0 <= y1``. ``score`` is the model's confidence where it gives one."""

    x0: float
    y0: float
    x1: float
    y1: float
    label: str = ""
    score: float | None = None

    @property
    def center(self) -> tuple[float, float]:
        return (0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1))

    @property
    def area(self) -> float:
        return max(0.0, self.x1 - self.x0) * max(0.0, self.y1 - self.y0)

    def to_json(self) -> list[float]:
        return [round(self.x0, 4), round(self.y0, 4), round(self.x1, 4), round(self.y1, 4)]


# ---------------------------------------------------------------------------------------------
# Reading a grounding VLM's reply
#
# The shapes below are the ones grounding VLMs document (and the ones seen from servers):
#
# - Qwen2.5-VL: a ```json fenced list of {"bbox_2d": [x1, y1, x2, y2], "label": ...} in absolute
#   pixels of the image the model saw;
# - Qwen2-VL / Qwen-VL: <|object_ref_start|>label<|object_ref_end|><|box_start|>(x1,y1),(x2,y2)
#   <|box_end|> (or <ref>..</ref><box>..</box>) on a 0-1000 grid; servers that strip special
#   tokens leave "label(x1,y1),(x2,y2)";
# - Gemini: {"box_2d": [ymin, xmin, ymax, xmax], "label": ...} on a 0-1000 grid;
# - general chat models: 0-1 floats, an object wrapping the list ({"boxes": [...]}), a bare
#   [x1, y1, x2, y2], prose around the JSON, or words saying the target is not there.

#: keys whose value is [x1, y1, x2, y2] (Qwen2.5-VL's bbox_2d first)
_XYXY_KEYS = ("bbox_2d", "bbox", "box", "bounding_box", "boundingbox", "bbox_xyxy", "coordinates", "coords")
#: keys whose value is [ymin, xmin, ymax, xmax] on 0-1000 (Gemini)
_YXYX_1000_KEYS = ("box_2d",)
#: corner keys of a box written as an object
_CORNER_KEYS = (
    ("x1", "y1", "x2", "y2"),
    ("xmin", "ymin", "xmax", "ymax"),
    ("left", "top", "right", "bottom"),
)
_LABEL_KEYS = ("label", "name", "object", "category", "class")
_SCORE_KEYS = ("score", "confidence", "conf", "probability")
#: what a "target absent" field reads like: {"present": false}
_PRESENCE_KEYS = ("present", "found", "visible", "detected")
#: most characters of a label kept (a model can write a paragraph there)
MAX_LABEL_CHARS = 200
#: JSON candidates tried per reply (fenced blocks and bracket spans), to bound the work
_MAX_CANDIDATES = 16

_NUM = r"(-?\d+(?:\.\d+)?)"
_TUPLE_PAIR = re.compile(rf"\(\s*{_NUM}\s*,\s*{_NUM}\s*\)\s*,?\s*(?:to\s*)?\(\s*{_NUM}\s*,\s*{_NUM}\s*\)")
#: a box array under a known key, for JSON that does not parse (cut off by max_tokens, quotes)
_KEYED_ARRAY = re.compile(
    r"""["']?(bbox_2d|box_2d|bbox|box|bounding_box)["']?\s*:\s*\[\s*"""
    rf"{_NUM}\s*,\s*{_NUM}\s*,\s*{_NUM}\s*,\s*{_NUM}\s*\]",
    re.IGNORECASE,
)
_LABEL_FIELD = re.compile(r"""["']label["']\s*:\s*["']([^"'\n]{0,200})["']""")
_ABSENT = re.compile(
    r"\b(?:none|nothing|null|absent|no\s+(?:such|boxes|box|objects?|instances?|matches)|"
    r"not\s+(?:found|present|visible|detected|seen|shown|there|(?:in|on)\s+(?:the|this)\b)|"
    r"(?:there\s+(?:is|are)|i\s+see)\s+no\b|"
    r"(?:cannot|can\s*not|can't|could\s*not|couldn't|unable\s+to|did\s*not|didn't|do\s*not|don't)"
    r"\s+(?:find|see|locate|detect|spot|identify)|"
    r"(?:does|do)\s*(?:not|n't)\s+(?:appear|contain|exist|show))",
    re.IGNORECASE,
)
_SCALE_1000 = 1000.0
#: largest value still read as a normalised coordinate (models overshoot 1.0 a little; a pixel
#: box that small would be a single pixel at the corner)
_NORMALISED_MAX = 1.05


@dataclass(frozen=True)
class _Raw:
    """One box as read, before deciding its scale: corners in x-then-y order."""

    coords: tuple[float, float, float, float]
    label: str = ""
    score: float | None = None
    #: the reply's format fixes a 0-1000 grid (Gemini's box_2d, Qwen2-VL's box tokens)
    grid_1000: bool = False


def parse_grounding_reply(text: str, width: int, height: int, *, who: str = "model") -> list[Box]:
    """The boxes a grounding VLM reported for an image of ``width`` x ``height`` pixels,
    normalised to [0, 1]; an empty list when the reply says the target is not there.

    Models disagree on the format and the scale, so this reads every documented shape (see the
    comment above) and decides the scale per reply: a format that implies a 0-1000 grid uses it;
    otherwise all values <= 1 (1.05: models overshoot) are normalised, values beyond the image
    (but <= 1000) are the 0-1000 grid, and anything else is pixels of the image. A server that
    shrinks large images before the model sees them (Qwen2.5-VL answers in pixels of what it
    saw) gives pixels of the smaller image, which no reply shows: send images it does not shrink. Corners are sorted, boxes clamped to the image, and
    boxes of no area (or with non-finite values) dropped. Raises :class:`MalformedReplyError`
    (quoting a clipped reply) when the reply holds no boxes and does not say there are none, or
    when its JSON is nested absurdly deep.
    """
    if width <= 0 or height <= 0:
        raise ValueError(f"image size must be positive, got {width}x{height}")
    text = text if isinstance(text, str) else ""
    raws = _read(text, who)
    if raws is None:
        raise MalformedReplyError(
            f"{who}: grounding reply holds no boxes (JSON, box tokens) and does not say the target "
            f"is absent: {_quote(text)!r}"
        )
    return _normalise(raws, width, height)


def _quote(text: str) -> str:
    return clip(text)


def _read(text: str, who: str) -> list[_Raw] | None:
    """The raw boxes of a reply; [] when it says there are none; None when it cannot be read."""
    tokens = _read_box_tokens(text)
    if tokens is not None:
        return tokens
    for candidate in _json_candidates(text):
        try:
            value = jsonio.loads(candidate)
        except json.JSONDecodeError as exc:
            if exc.msg.startswith("nested too deeply"):  # jsonio's word for a RecursionError
                raise MalformedReplyError(
                    f"{who}: grounding reply's JSON is nested too deeply to read: {_quote(text)!r}"
                ) from exc
            continue
        raws = _from_json(value)
        if raws is not None:
            return raws
    keyed = _read_keyed_arrays(text)
    if keyed:
        return keyed
    pairs = [_floats(m.groups()) for m in _TUPLE_PAIR.finditer(text)]
    if pairs:  # Qwen2-VL with its special tokens stripped by the server: still its 0-1000 grid
        grid = max(v for p in pairs for v in p) > _NORMALISED_MAX
        return [_Raw(p, grid_1000=grid) for p in pairs]
    return [] if _ABSENT.search(text) else None


def _floats(values: tuple[str, ...]) -> tuple[float, float, float, float]:
    x0, y0, x1, y1 = (float(v) for v in values)
    return (x0, y0, x1, y1)


def _spans(text: str, opener: str, closer: str) -> list[tuple[int, int, str]]:
    """(start, end, inside) of each ``opener ... closer`` in ``text``; str.find keeps it linear."""
    out: list[tuple[int, int, str]] = []
    start = text.find(opener)
    while start >= 0:
        inner = start + len(opener)
        end = text.find(closer, inner)
        if end < 0:
            break
        out.append((start, end + len(closer), text[inner:end]))
        start = text.find(opener, end + len(closer))
    return out


def _read_box_tokens(text: str) -> list[_Raw] | None:
    """Qwen2-VL's (and Qwen-VL's) box tokens, labelled by the object reference before them;
    None when the reply has no box tokens."""
    if "<|box_start|>" not in text and "<box>" not in text:
        return None
    refs = sorted(
        _spans(text, "<|object_ref_start|>", "<|object_ref_end|>") + _spans(text, "<ref>", "</ref>")
    )
    ref_ends = [end for _start, end, _inside in refs]  # ascending: the spans do not overlap
    boxes = _spans(text, "<|box_start|>", "<|box_end|>") + _spans(text, "<box>", "</box>")
    out: list[_Raw] = []
    for start, _end, inside in boxes:
        last = bisect.bisect_right(ref_ends, start) - 1  # the nearest reference before the box
        label = refs[last][2].strip()[:MAX_LABEL_CHARS] if last >= 0 else ""
        out.extend(_Raw(_floats(m.groups()), label, grid_1000=True) for m in _TUPLE_PAIR.finditer(inside))
    return out or None


def _json_candidates(text: str) -> list[str]:
    """Texts that may be the reply's JSON, likeliest first: fenced blocks, the whole reply, and
    the spans from the first ``[``/``{`` to the last ``]``/``}``."""
    out: list[str] = []
    for _start, _end, inside in _spans(text, "```", "```")[: _MAX_CANDIDATES - 3]:
        body = inside.strip()
        if body[:4].lower() == "json":
            body = body[4:]
        out.append(body.strip())
    out.append(text.strip())
    spans = []
    for opener, closer in (("[", "]"), ("{", "}")):
        start, end = text.find(opener), text.rfind(closer)
        if 0 <= start < end:
            spans.append((start, text[start : end + 1]))
    out.extend(span for _start, span in sorted(spans))
    return [c for c in out if c[:1] in ("[", "{")]


def _from_json(value: Any, label: str = "") -> list[_Raw] | None:
    """The raw boxes in a parsed JSON reply; [] for an explicit "none" (``[]``, ``{}``, null,
    ``{"present": false}``); None when the value does not look like boxes at all. ``label`` is
    the label of an enclosing object, for boxes that carry none."""
    if value is None:
        return []
    if isinstance(value, list):
        if not value:
            return []
        corners = _corners(value)
        if corners is not None:  # a bare [x1, y1, x2, y2]
            return [_Raw(corners, label)]
        out: list[_Raw] = []
        for item in value:
            if isinstance(item, dict):
                out.extend(_from_object(item, label) or [])
            elif isinstance(item, list) and (corners := _corners(item)) is not None:
                out.append(_Raw(corners, label))
        return out or None
    if isinstance(value, dict):
        if not value:
            return []
        raws = _from_object(value, label)
        if raws is not None:
            return raws
        own = _label(value) or label
        for inner in value.values():  # {"boxes": [...]}, {"objects": [...]}, {"result": {...}}
            if isinstance(inner, (list, dict)):
                raws = _from_json(inner, own)
                if raws is not None:
                    return raws
        lowered = {str(k).lower(): v for k, v in value.items()}
        if any(lowered.get(k) is False for k in _PRESENCE_KEYS):
            return []
    return None


def _label(item: dict[str, Any]) -> str:
    lowered = {str(k).lower(): v for k, v in item.items()}
    label = next((lowered[k] for k in _LABEL_KEYS if isinstance(lowered.get(k), str)), "")
    return label[:MAX_LABEL_CHARS]


def _from_object(item: dict[str, Any], label: str = "") -> list[_Raw] | None:
    """The box(es) of one JSON object (one box, or several under one key as a list of boxes);
    None when it carries none."""
    lowered = {str(k).lower(): v for k, v in item.items()}
    label = _label(item) or label
    score = next((_number(lowered[k]) for k in _SCORE_KEYS if k in lowered), None)
    if score is not None and not 0.0 <= score <= 1.0:
        score = None
    for key in (*_YXYX_1000_KEYS, *_XYXY_KEYS):
        value = lowered.get(key)
        one = _corners(value)
        if one is not None:
            found = [one]
        elif isinstance(value, list):  # {"bbox_2d": [[...], [...]], "label": "cup"}
            found = [c for c in map(_corners, value) if c is not None]
        else:
            found = []
        if not found:
            continue
        if key in _YXYX_1000_KEYS:
            return [_Raw((x0, y0, x1, y1), label, score, grid_1000=True) for y0, x0, y1, x1 in found]
        return [_Raw(c, label, score) for c in found]
    for names in _CORNER_KEYS:
        values = [_number(lowered.get(n)) for n in names]
        if all(v is not None for v in values):
            x0, y0, x1, y1 = (float(v) for v in values)  # type: ignore[arg-type]
            return [_Raw((x0, y0, x1, y1), label, score)]
    return None


def _number(value: Any) -> float | None:
    """A JSON number (or a numeric string) as a float; None for anything else, bools included."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str) and len(value) < 32:
        try:
            return float(value)
        except ValueError:
            return None
    return None


def _corners(value: Any) -> tuple[float, float, float, float] | None:
    """Four numbers from ``[a, b, c, d]`` or ``[[a, b], [c, d]]``; None otherwise."""
    if not isinstance(value, list):
        return None
    if len(value) == 2 and all(isinstance(p, list) and len(p) == 2 for p in value):
        value = [*value[0], *value[1]]
    if len(value) != 4:
        return None
    numbers = [_number(v) for v in value]
    if any(n is None for n in numbers):
        return None
    a, b, c, d = (float(n) for n in numbers)  # type: ignore[arg-type]
    return (a, b, c, d)


def _read_keyed_arrays(text: str) -> list[_Raw]:
    """Boxes under known keys in JSON that does not parse (a reply cut off mid-list, single
    quotes), each labelled by a ``"label"`` in the same object where there is one."""
    out: list[_Raw] = []
    for match in _KEYED_ARRAY.finditer(text):
        key = match.group(1).lower()
        a, b, c, d = (float(v) for v in match.groups()[1:])
        open_at = text.rfind("{", 0, match.start())
        close_at = text.find("}", match.end())
        obj = text[max(open_at, 0) : close_at if close_at >= 0 else len(text)]
        found = _LABEL_FIELD.search(obj)
        label = found.group(1) if found else ""
        if key in _YXYX_1000_KEYS:
            out.append(_Raw((b, a, d, c), label, grid_1000=True))
        else:
            out.append(_Raw((a, b, c, d), label))
    return out


def _normalise(raws: list[_Raw], width: int, height: int) -> list[Box]:
    """Decide the scale of the boxes without a fixed grid (one scale for all of them: a model
    uses one convention per reply), then make normalised, clamped, sorted boxes of some area."""
    raws = [r for r in raws if all(math.isfinite(v) for v in r.coords)]
    free = [r for r in raws if not r.grid_1000]
    scale_x, scale_y = _scale(free, width, height)
    out: list[Box] = []
    for raw in raws:
        sx, sy = (_SCALE_1000, _SCALE_1000) if raw.grid_1000 else (scale_x, scale_y)
        x0, y0, x1, y1 = raw.coords
        x0, x1 = sorted((_unit(x0 / sx), _unit(x1 / sx)))
        y0, y1 = sorted((_unit(y0 / sy), _unit(y1 / sy)))
        if x1 > x0 and y1 > y0:
            out.append(Box(x0, y0, x1, y1, label=raw.label, score=raw.score))
    return out


def _scale(raws: list[_Raw], width: int, height: int) -> tuple[float, float]:
    """Divisors (x, y) that turn the values of ``raws`` into [0, 1]."""
    if not raws:
        return float(width), float(height)
    xs = [v for r in raws for v in (r.coords[0], r.coords[2])]
    ys = [v for r in raws for v in (r.coords[1], r.coords[3])]
    if max(xs + ys) <= _NORMALISED_MAX:
        return 1.0, 1.0
    # Qwen2.5-VL reports pixels of its resized input (sides rounded to multiples of 28), which
    # can pass the image's edge by a few pixels: that is not yet a 0-1000 grid
    beyond = max(xs) > width + max(28.0, 0.05 * width) or max(ys) > height + max(28.0, 0.05 * height)
    if beyond and max(xs + ys) <= _SCALE_1000 * 1.001:
        return _SCALE_1000, _SCALE_1000
    return float(width), float(height)


def _unit(value: float) -> float:
    return min(max(value, 0.0), 1.0)
