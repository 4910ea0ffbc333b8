"""The ``sim`` VLM itself: options, which recording a segment belongs to, the drop model and the
three tasks (see :mod:`metamemory.backends.sim` for what it simulates)."""

from __future__ import annotations

import re
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ...errors import BackendError
from ...types import recording_of
from ..base import VLM, CaptionRequest, GroundingRequest, MapChoice, Verification
from ..registry import register
from .captions import compose_caption
from .grounding import BOX_NOISE, MISS_RATE, ground_frames
from .mapreader import question_kind, rank_candidates, reason
from .seeded import stable_random
from .target import Target, names_in
from .truth import Observation, SeenObject, SimRecording

if TYPE_CHECKING:
    from PIL.Image import Image

    from ...types import MemoryRecord
    from ..boxes import Box

_DEFAULTS = {
    "drop_rate": 0.3,
    "verify_error": 0.05,
    "map_noise": 0.1,
    "seed": 0,
    "view_range": 10.0,
    "miss_rate": MISS_RATE,
    "box_noise": BOX_NOISE,
}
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
    "miss": "miss_rate",
    "miss_rate": "miss_rate",
    "box_noise": "box_noise",
}
_MAX_DROP = 0.95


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
        miss_rate: float | None = None,
        box_noise: float | None = None,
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
            "miss_rate": miss_rate,
            "box_noise": box_noise,
        }
        params |= {k: v for k, v in given.items() if v is not None}
        for k in ("drop_rate", "verify_error", "map_noise", "miss_rate"):
            if not 0.0 <= float(params[k]) <= 1.0:
                raise BackendError(f"sim VLM: {k} must be in [0, 1], got {params[k]}")
        if float(params["view_range"]) <= 0:
            raise BackendError(f"sim VLM: view_range must be positive, got {params['view_range']}")
        self.drop_rate = float(params["drop_rate"])
        self.verify_error = float(params["verify_error"])
        self.map_noise = float(params["map_noise"])
        self.seed = int(params["seed"])
        self.view_range = float(params["view_range"])
        self.miss_rate = float(params["miss_rate"])
        self.box_noise = float(params["box_noise"])
        if self.box_noise < 0:
            raise BackendError(f"sim VLM: box_noise must be 0 or more, got {self.box_noise}")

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
        recording_id = recording_of(request.segment_id)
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

    def ground(self, request: GroundingRequest) -> list[list[Box]]:
        """Boxes projected from the ground truth (see :mod:`.grounding`); one model call per frame
        that has an image, as a pixel-reading model would make."""
        t0 = time.perf_counter()
        if request.camera is None:
            raise BackendError("sim VLM: grounding needs the frames' camera model (the memory's views)")
        record = request.record
        rec = self._recording(record.recording_id, record.start_time, record.end_time)
        rec.load()
        visible: list[list[str]] = []
        for view, image in zip(request.frames, request.images, strict=True):
            if image is None:
                visible.append([])
                continue
            lines = rec.frames_between(view.timestamp, view.timestamp)
            visible.append([str(v["id"]) for line in lines[:1] for v in line.get("visible", [])])
        boxes = ground_frames(
            request.target,
            [(v.timestamp, v.pose) for v in request.frames],
            visible,
            rec.objects,
            request.camera,
            seed=self.seed,
            miss_rate=self.miss_rate,
            box_noise=self.box_noise,
        )
        calls = sum(image is not None for image in request.images)
        elapsed = time.perf_counter() - t0
        for _ in range(calls):
            self.usage.add(seconds=elapsed / max(calls, 1))
        return boxes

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
        return MapChoice(label=str(chosen["label"]), reasoning=reason(kind, wanted, chosen))


register("vlm", "sim")(SimulatedVLM)
