"""Errors a user can act on. Each message says what went wrong, where, and what to do."""

from __future__ import annotations


class MetamemoryError(Exception):
    """Base class: the CLI prints these without a traceback."""


class RecordingError(MetamemoryError):
    """A recording cannot be read: missing files, poses out of order, an empty recording..."""


class UnreadableFrameError(RecordingError):
    """One frame cannot be decoded. The build skips it, counts it and warns."""


class BackendError(MetamemoryError):
    """A model backend failed: unreachable endpoint, bad reply, unknown provider..."""


class EndpointUnreachableError(BackendError):
    pass


class MalformedReplyError(BackendError):
    pass


class StoreError(MetamemoryError):
    """The memory store cannot be opened or written."""


class MemoryMismatchError(MetamemoryError):
    """A memory directory was built with another embedder (or an unknown format version)."""
