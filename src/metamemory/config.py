"""One settings object, merged from (lowest to highest precedence):

1. defaults below;
2. a TOML config file: ``--config FILE``, else ``$METAMEMORY_CONFIG``, else ``./metamemory.toml``
   if present (keys are the field names, e.g. ``vlm = "openai:gpt-4o"``, ``base_url = ...``);
3. environment: ``OPENAI_API_KEY``, ``OPENAI_BASE_URL``, ``METAMEMORY_VLM``,
   ``METAMEMORY_EMBEDDER``, ``METAMEMORY_LLM``;
4. command-line flags (only those the user actually passed).
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from .errors import MetamemoryError
from .redact import register_secret

DEFAULT_EMBEDDER = "st:all-MiniLM-L6-v2"


@dataclass
class Settings:
    vlm: str | None = None
    embedder: str = DEFAULT_EMBEDDER
    llm: str | None = None
    base_url: str | None = None
    api_key: str | None = None
    #: model requests in flight at once during a build
    concurrency: int = 4
    #: seconds before one model request is abandoned
    timeout: float = 60.0
    #: retries on 429 / 5xx / connection errors, with exponential backoff
    max_retries: int = 4

    def backend_options(self) -> dict[str, Any]:
        """Options passed to OpenAI-compatible backends (others ignore what they do not use)."""
        return {
            "base_url": self.base_url,
            "api_key": self.api_key,
            "timeout": self.timeout,
            "max_retries": self.max_retries,
        }

    def as_dict(self) -> dict[str, Any]:
        data = asdict(self)
        if data["api_key"]:
            data["api_key"] = "***"
        return data


_ENV = {
    "api_key": "OPENAI_API_KEY",
    "base_url": "OPENAI_BASE_URL",
    "vlm": "METAMEMORY_VLM",
    "embedder": "METAMEMORY_EMBEDDER",
    "llm": "METAMEMORY_LLM",
}


def load_settings(config_file: str | os.PathLike[str] | None = None, **flags: Any) -> Settings:
    """Merge defaults, config file, environment and the flags that are not None."""
    settings = Settings()
    names = {f.name for f in fields(Settings)}

    path = config_file or os.environ.get("METAMEMORY_CONFIG")
    if path is None and Path("metamemory.toml").exists():
        path = "metamemory.toml"
    if path is not None:
        try:
            data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
        except FileNotFoundError as exc:
            raise MetamemoryError(f"config file {path} does not exist") from exc
        except tomllib.TOMLDecodeError as exc:
            raise MetamemoryError(f"config file {path} is not valid TOML: {exc}") from exc
        unknown = set(data) - names
        if unknown:
            raise MetamemoryError(
                f"config file {path}: unknown keys {sorted(unknown)}; known keys are {sorted(names)}"
            )
        for key, value in data.items():
            setattr(settings, key, value)

    for key, var in _ENV.items():
        if os.environ.get(var):
            setattr(settings, key, os.environ[var])

    for key, value in flags.items():
        if key not in names:
            raise TypeError(f"unknown setting {key!r}")
        if value is not None:
            setattr(settings, key, value)
    register_secret(settings.api_key)  # masked in every report, log and trace from now on
    return settings
