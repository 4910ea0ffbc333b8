"""Reading a multipart upload of frames + poses (``POST /v1/segments``): its parts, and how the
OpenAPI document describes the request body (a JSON list of captioned segments, or the upload)."""

from __future__ import annotations

from typing import Any

from starlette.requests import Request

from .errors import InvalidRequestError, ServiceError
from .frames import MAX_FRAMES_PER_UPLOAD, POSES_PART, SEGMENT_PART


class IncompleteUploadError(ServiceError):
    """A multipart body cut short (no closing boundary)."""

    status = 400
    code = "invalid_multipart"


SEGMENTS_BODY: dict[str, Any] = {
    "requestBody": {
        "required": True,
        "content": {
            "application/json": {
                "schema": {},
                "example": [
                    {
                        "caption": "a red fire extinguisher on the wall",
                        "time": 1700000012.5,
                        "position": [3.2, -1.0],
                    }
                ],
            },
            "multipart/form-data": {
                "schema": {
                    "type": "object",
                    "required": ["poses"],
                    "properties": {
                        "poses": {
                            "type": "string",
                            "description": 'a JSON list of {"time", "position": [x, y(, z)], "yaw"?} '
                            "or odometry.txt text (timestamp x y z [yaw | qx qy qz qw] per line)",
                        },
                        "segment": {
                            "type": "string",
                            "description": "optional: the upload is one segment its sender cut, "
                            '{"recording", "index", "origin", "start_time"?}, stored as <recording>-<index>',
                        },
                        "frame": {
                            "type": "array",
                            "items": {"type": "string", "format": "binary"},
                            "description": "PNG/JPEG frames, each file named <unix-timestamp>.png|jpg",
                        },
                    },
                }
            },
        },
    }
}


async def _text(value: Any, name: str) -> str:
    from starlette.datastructures import UploadFile

    data = await value.read() if isinstance(value, UploadFile) else value.encode("utf-8")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise InvalidRequestError(f"field {name!r} is not UTF-8 text", field=name) from None


async def read_frames(request: Request) -> tuple[str, list[tuple[str, str | None, bytes]], str | None, Any]:
    """The upload's ``poses`` text, its images ``(part name, file name, bytes)``, its ``segment``
    text (None without), and the form (close it when done); a clear error for a bad body."""
    from starlette.datastructures import UploadFile

    boundary = request.headers.get("content-type", "").partition("boundary=")[2].split(";")[0].strip('" ')
    if not boundary or not (await request.body()).rstrip().endswith(f"--{boundary}--".encode("latin-1")):
        # a body cut short (client gone, proxy limit) would give a form of the parts it got
        raise IncompleteUploadError(
            "the multipart body is incomplete (no closing boundary): send the whole upload again",
            field="body",
        )
    try:
        form = await request.form(max_files=MAX_FRAMES_PER_UPLOAD + 1, max_fields=100)
    except Exception as exc:  # a malformed multipart body (python-multipart / starlette errors)
        raise InvalidRequestError(f"the multipart body cannot be read: {exc}", field="body") from None
    try:
        texts: dict[str, str] = {}
        images: list[tuple[str, str | None, bytes]] = []
        for name, value in form.multi_items():
            if name in (POSES_PART, SEGMENT_PART):
                if name in texts:
                    raise InvalidRequestError(f"send one {name!r} part", field=name)
                texts[name] = await _text(value, name)
            elif isinstance(value, UploadFile):
                images.append((name, value.filename, await value.read()))
            else:
                raise InvalidRequestError(
                    f"unknown text part {name!r}; an upload has a 'poses' part, image files and "
                    "optionally a 'segment' part",
                    field=name[:40],
                )
        if POSES_PART not in texts:
            raise InvalidRequestError(
                "no 'poses' part: send the frames' poses (JSON list or odometry.txt text)", field="poses"
            )
    except BaseException:
        await form.close()
        raise
    return texts[POSES_PART], images, texts.get(SEGMENT_PART), form


__all__ = ["SEGMENTS_BODY", "IncompleteUploadError", "read_frames"]
