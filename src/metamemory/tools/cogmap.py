"""The cognitive map: a rule-based drawing of a query's landmarks and routes for a VLM to read.

It shows the memory positions faintly (where the robot has been), the shortest routes with their
lengths, start (S), end (E) and candidate (C) markers labelled with their coordinates, an
optional direction indicator from the first start, a north arrow, a scale bar and a legend.
The view is square with equal aspect, framed on the landmarks and routes (the memory positions
alone frame it when there are none). matplotlib (Agg) is imported only when a map is drawn.
"""

from __future__ import annotations

import io
import math
import os
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..compass import POINTS, compass_point, unit_vector
from ..errors import MetamemoryError

if TYPE_CHECKING:
    from PIL.Image import Image

_ROUTE_COLORS = ("#e6194b", "#f58231", "#911eb4", "#42d4f4", "#f032e6", "#9a6324")
_KINDS = {  # prefix, marker, colour, legend text
    "start": ("S", "^", "#2ca02c", "start S"),
    "end": ("E", "s", "#d62728", "end E"),
    "candidate": ("C", "o", "#1f5fbf", "candidate C"),
}
_FONT_PT = 8.5


class CognitiveMapError(MetamemoryError):
    """The cognitive map was asked to draw something malformed."""


@dataclass
class CognitiveMap:
    """A rendered map: ``image`` (PIL RGB) and ``labels``, every text drawn on it."""

    image: Image
    labels: list[str]

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the map as PNG (or any format PIL infers from the suffix)."""
        self.image.save(path)

    def png_bytes(self) -> bytes:
        buf = io.BytesIO()
        self.image.save(buf, format="PNG")
        return buf.getvalue()


class DeferredCognitiveMap(CognitiveMap):
    """A :class:`CognitiveMap` drawn on first use of :attr:`image` or :attr:`labels` (or a save):
    MI makes one for every question, and the offline rule reader never looks at it, so the
    drawing (~200 ms at 800 px) is paid only by a VLM that reads it or a caller that keeps it.
    The arguments are checked at once, as :func:`render_cognitive_map` checks them."""

    def __init__(self, **arguments: Any) -> None:
        _check_arguments(**arguments)
        self._arguments = arguments
        self._drawn: CognitiveMap | None = None
        self._lock = threading.Lock()

    def _draw(self) -> CognitiveMap:
        with self._lock:
            if self._drawn is None:
                self._drawn = render_cognitive_map(**self._arguments)
            return self._drawn

    @property
    def drawn(self) -> bool:
        """Whether the map has been drawn yet."""
        return self._drawn is not None

    @property  # type: ignore[override]
    def image(self) -> Image:
        return self._draw().image

    @property  # type: ignore[override]
    def labels(self) -> list[str]:
        return self._draw().labels

    def __repr__(self) -> str:
        return f"DeferredCognitiveMap(drawn={self.drawn})"

    def marked(self, chosen: tuple[float, float]) -> DeferredCognitiveMap:
        """The same map with the chosen candidate marked (a new map, drawn when looked at)."""
        return DeferredCognitiveMap(**{**self._arguments, "chosen": (float(chosen[0]), float(chosen[1]))})


def answer_map(answer: Any) -> CognitiveMap | None:
    """An answer's cognitive map with the candidate it chose marked (where the answer's thing was
    seen from, the candidates' own positions; else the answer's position), for a person to look at
    (``ask --map``, the web map, the demo's report). None when MI drew no map."""
    cmap = getattr(answer, "cognitive_map", None)
    point = answer.seen_from if getattr(answer, "seen_from", None) is not None else answer.position
    if cmap is None or point is None or not isinstance(cmap, DeferredCognitiveMap):
        return cmap
    return cmap.marked((point[0], point[1]))


def deferred_cognitive_map(**arguments: Any) -> DeferredCognitiveMap:
    """:func:`render_cognitive_map`'s map, checked now and drawn when first looked at."""
    return DeferredCognitiveMap(**arguments)


def _check_arguments(
    background: Any = None,
    routes: Sequence[Any] = (),
    starts: Sequence[Any] = (),
    ends: Sequence[Any] = (),
    candidates: Sequence[Any] = (),
    direction: str | None = None,
    title: str = "",
    size_px: int = 800,
    max_background: int = 5000,
    chosen: tuple[float, float] | None = None,
) -> None:
    """What :func:`render_cognitive_map` refuses before it draws, refused the same way."""
    if not 200 <= int(size_px) <= 4000:
        raise CognitiveMapError(f"cognitive map size_px must be between 200 and 4000, got {size_px}")
    bg = np.asarray(background if background is not None else np.zeros((0, 2)), dtype=np.float64)
    if bg.size and (bg.ndim != 2 or bg.shape[1] not in (2, 3)):
        raise CognitiveMapError(
            f"cognitive map background: expected (n, 2) or (n, 3) positions, got {bg.shape}"
        )
    _routes(routes)
    _markers(starts, "start")
    _markers(ends, "end")
    _markers(candidates, "candidate")
    if direction:
        _direction_vector(direction)


def _direction_vector(direction: str) -> tuple[str, float, float]:
    word, vector = compass_point(direction), unit_vector(direction)
    if word is None or vector is None:
        raise CognitiveMapError(
            f"cognitive map: unknown direction {direction!r}; use one of {', '.join(POINTS)}"
        )
    return word, vector[0], vector[1]


def _markers(items: Sequence[Any], kind: str) -> list[tuple[str, float, float]]:
    out = []
    for i, item in enumerate(items):
        try:
            label, x, y = item[0], float(item[1]), float(item[2])
        except (TypeError, ValueError, IndexError):
            raise CognitiveMapError(
                f"cognitive map {kind} #{i}: expected (label, x, y), got {item!r}"
            ) from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise CognitiveMapError(f"cognitive map {kind} #{i}: coordinates must be finite, got ({x}, {y})")
        out.append((str(label) or f"{_KINDS[kind][0]}{i + 1}", x, y))
    return out


def _routes(routes: Sequence[Any]) -> list[tuple[np.ndarray, float]]:
    out = []
    for i, r in enumerate(routes):
        wp = r.get("waypoints") if isinstance(r, dict) else getattr(r, "waypoints", None)
        length = r.get("length") if isinstance(r, dict) else getattr(r, "length", None)
        arr = np.asarray(wp if wp is not None else [], dtype=np.float64)
        if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 2 or length is None:
            raise CognitiveMapError(f"cognitive map route #{i}: needs waypoints [(x, y), ...] and a length")
        out.append((arr[:, :2], float(length)))
    return out


def _scale_length(span: float) -> float:
    """A round length (1, 2 or 5 x 10^k m) near a fifth of the view."""
    target = span / 5.0
    base = 10.0 ** math.floor(math.log10(target))
    return max(m * base for m in (1, 2, 5) if m * base <= target)


def _place_labels(ax: Any, items: list[tuple[str, float, float, str]], dpi: float) -> None:
    """Annotate each (text, x, y, colour), choosing among a few offsets the one that overlaps
    the least with labels and markers already placed and stays inside the axes."""
    trans = ax.transData
    box = ax.get_window_extent()
    h = _FONT_PT * dpi / 72.0 + 4
    char_w = 0.58 * _FONT_PT * dpi / 72.0
    pts = trans.transform(np.array([[x, y] for _, x, y, _ in items])) if items else np.zeros((0, 2))
    taken = [(px - 6, py - 6, px + 6, py + 6) for px, py in pts]
    inverse = trans.inverted()
    leaders: list[list[tuple[float, float]]] = []
    leader_colours: list[str] = []

    def overlap(a: tuple[float, ...], b: tuple[float, ...]) -> float:
        return max(0.0, min(a[2], b[2]) - max(a[0], b[0])) * max(0.0, min(a[3], b[3]) - max(a[1], b[1]))

    for (text, _x, _y, colour), (px, py) in zip(items, pts, strict=True):
        w = len(text) * char_w + 6
        offsets = [(9, 7), (9, -7 - h), (-9 - w, 7), (-9 - w, -7 - h), (-w / 2, 11), (-w / 2, -11 - h)]
        offsets += [(9, 7 + h), (9, -7 - 2 * h), (-9 - w, 7 + h), (-9 - w, -7 - 2 * h)]
        best, best_cost = offsets[0], math.inf
        for dx, dy in offsets:
            b = (px + dx, py + dy, px + dx + w, py + dy + h)
            outside = (b[2] - b[0]) * (b[3] - b[1]) - overlap(b, (box.x0, box.y0, box.x1, box.y1))
            cost = sum(overlap(b, t) for t in taken) + 2 * outside
            if cost < best_cost - 1e-9:
                best, best_cost = (dx, dy), cost
        dx, dy = best
        taken.append((px + dx, py + dy, px + dx + w, py + dy + h))
        # plain text + one leader collection: annotate() with fancy boxes and arrows costs ~10 ms a label
        lx, ly = inverse.transform((px + dx + 3, py + dy + 2))
        ax.text(
            lx,
            ly,
            text,
            fontsize=_FONT_PT,
            ha="left",
            va="bottom",
            color="black",
            zorder=6,
            bbox={"boxstyle": "square,pad=0.15", "fc": "white", "ec": colour, "alpha": 0.85, "lw": 0.8},
        )
        # a thin leader from label to marker keeps displaced labels attributable (stops 5 px short)
        vx, vy = px + dx + 3 - px, py + dy + 2 - py
        norm = math.hypot(vx, vy) or 1.0
        start = inverse.transform((px + 5 * vx / norm, py + 5 * vy / norm))
        leaders.append([tuple(start), (lx, ly)])
        leader_colours.append(colour)
    if leaders:
        from matplotlib.collections import LineCollection

        ax.add_collection(LineCollection(leaders, colors=leader_colours, linewidths=0.7, zorder=5.5))


def render_cognitive_map(
    background: Any,
    routes: Sequence[Any],
    starts: Sequence[Any],
    ends: Sequence[Any],
    candidates: Sequence[Any],
    direction: str | None = None,
    title: str = "",
    size_px: int = 800,
    max_background: int = 5000,
    chosen: tuple[float, float] | None = None,
) -> CognitiveMap:
    """Draw the cognitive map.

    ``background``: (n, 2|3) memory positions (at most ``max_background`` in view are drawn, a
    fixed random subsample). ``routes``: objects or dicts with ``waypoints`` and ``length``
    (e.g. :class:`metamemory.topomap.Route`). ``starts`` / ``ends`` / ``candidates``:
    ``(label, x, y)``, drawn as "label (x, y)"; an empty label becomes S1, E2, C3...
    ``direction`` ("west", "north-east", ...) draws an arrow from the first start. ``chosen``
    (x, y) rings the candidate the answer chose.
    """
    if not 200 <= int(size_px) <= 4000:
        raise CognitiveMapError(f"cognitive map size_px must be between 200 and 4000, got {size_px}")
    bg = np.asarray(background if background is not None else np.zeros((0, 2)), dtype=np.float64)
    if bg.size == 0:
        bg = np.zeros((0, 2))
    if bg.ndim != 2 or bg.shape[1] not in (2, 3):
        raise CognitiveMapError(
            f"cognitive map background: expected (n, 2) or (n, 3) positions, got {bg.shape}"
        )
    bg = bg[np.isfinite(bg[:, :2]).all(axis=1), :2]
    route_list = _routes(routes)
    marks = {
        "start": _markers(starts, "start"),
        "end": _markers(ends, "end"),
        "candidate": _markers(candidates, "candidate"),
    }
    dir_info = _direction_vector(direction) if direction else None

    focus = [np.array([[x, y] for _, x, y in m]) for m in marks.values() if m]
    focus += [w for w, _ in route_list]
    pts = np.concatenate(focus) if focus else bg
    if len(pts) == 0:
        pts = np.zeros((1, 2))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = max(float((hi - lo).max()) * 1.3, 10.0)
    arrow = None
    if dir_info is not None:
        # The indicator starts at the first start and is part of the framed content.
        word, ux, uy = dir_info
        ox, oy = marks["start"][0][1:] if marks["start"] else tuple((lo + hi) / 2)
        length = 0.25 * span
        arrow = (word, ox, oy, ox + ux * length, oy + uy * length)
        lo = np.minimum(lo, arrow[3:])
        hi = np.maximum(hi, arrow[3:])
        span = max(float((hi - lo).max()) * 1.3, 10.0)
    cx, cy = (lo + hi) / 2
    x0, x1, y0, y1 = cx - span / 2, cx + span / 2, cy - span / 2, cy + span / 2

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.text import Text
    from PIL import Image as PILImage

    dpi = 100.0
    fig = Figure(figsize=(size_px / dpi, size_px / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.085, 0.065, 0.89, 0.89))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.tick_params(labelsize=7)
    ax.grid(True, color="#eeeeee", lw=0.6, zorder=0)
    if title:
        ax.set_title(title, fontsize=9.5)

    handles: list[Any] = []
    in_view = bg[(bg[:, 0] >= x0) & (bg[:, 0] <= x1) & (bg[:, 1] >= y0) & (bg[:, 1] <= y1)]
    if len(in_view) > max_background:
        pick = np.random.default_rng(0).choice(len(in_view), max_background, replace=False)
        in_view = in_view[np.sort(pick)]
    if len(in_view):
        ax.scatter(in_view[:, 0], in_view[:, 1], s=3, c="#b0b0b0", alpha=0.6, lw=0, zorder=1)
        handles.append(Line2D([], [], ls="", marker="o", ms=3, color="#b0b0b0", label="memory positions"))
    for k, (w, length) in enumerate(route_list):
        colour = _ROUTE_COLORS[k % len(_ROUTE_COLORS)]
        # Later routes are drawn thinner on top, so shared stretches show every route's colour.
        lw = max(1.4, 4.2 - 1.1 * k)
        (line,) = ax.plot(w[:, 0], w[:, 1], color=colour, lw=lw, alpha=0.9, zorder=3)
        line.set_label(f"route {k + 1}: {length:.1f} m")
        handles.append(line)

    label_items = []
    for kind, items in marks.items():
        if not items:
            continue
        _, marker, colour, legend = _KINDS[kind]
        xy = np.array([[x, y] for _, x, y in items])
        ax.scatter(xy[:, 0], xy[:, 1], s=90, marker=marker, c=colour, edgecolors="black", lw=0.8, zorder=5)
        handles.append(Line2D([], [], ls="", marker=marker, ms=8, color=colour, mec="black", label=legend))
        label_items += [(f"{lab} ({x:.1f}, {y:.1f})", x, y, colour) for lab, x, y in items]

    if chosen is not None:
        ax.scatter([chosen[0]], [chosen[1]], s=420, marker="o", facecolors="none", edgecolors="#ffbf00", lw=3.2, zorder=6)
        handles.append(Line2D([], [], ls="", marker="o", ms=12, mfc="none", mec="#ffbf00", mew=2.5, label="chosen"))
        label_items.append((f"chosen ({chosen[0]:.1f}, {chosen[1]:.1f})", chosen[0], chosen[1], "#a67c00"))

    if arrow is not None:
        word, ox, oy, tx, ty = arrow
        ax.annotate(
            "",
            xy=(tx, ty),
            xytext=(ox, oy),
            arrowprops={"arrowstyle": "-|>", "color": "#2ca02c", "lw": 2.0, "ls": "--"},
            zorder=4,
        )
        ax.text(
            tx + (tx - ox) * 0.08,
            ty + (ty - oy) * 0.08,
            word,
            fontsize=_FONT_PT + 1,
            color="#1b6e1b",
            ha="center",
            va="center",
            fontweight="bold",
            zorder=6,
        )
        handles.append(Line2D([], [], color="#2ca02c", lw=2, ls="--", label=f"direction: {word}"))

    # North arrow (top right) and scale bar (bottom left).
    ax.annotate(
        "",
        xy=(0.95, 0.965),
        xytext=(0.95, 0.865),
        xycoords="axes fraction",
        arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 2.2},
        zorder=7,
    )
    ax.text(0.95, 0.84, "N", transform=ax.transAxes, ha="center", va="top", fontsize=12, fontweight="bold")
    bar = _scale_length(span)
    bx, by = x0 + 0.04 * span, y0 + 0.04 * span
    ax.plot([bx, bx + bar], [by, by], color="black", lw=3, solid_capstyle="butt", zorder=7)
    ax.plot([bx, bx], [by - 0.008 * span, by + 0.008 * span], color="black", lw=1.5, zorder=7)
    ax.plot([bx + bar, bx + bar], [by - 0.008 * span, by + 0.008 * span], color="black", lw=1.5, zorder=7)
    ax.text(
        bx + bar / 2, by + 0.012 * span, f"{bar:g} m", ha="center", va="bottom", fontsize=_FONT_PT, zorder=7
    )

    _place_labels(ax, label_items, dpi)
    if handles:
        ax.legend(handles=handles, loc="upper left", fontsize=7.5, framealpha=0.85)

    canvas.draw()
    image = PILImage.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
    labels: list[str] = []
    for t in fig.findobj(Text):
        s = t.get_text()
        if s and t.get_visible() and s not in labels:
            labels.append(s)
    return CognitiveMap(image=image.convert("RGB"), labels=labels)
