"""One registry for every backend, built-in or third-party, named by ``provider:model`` strings.

>>> register("embedder", "st")(SentenceTransformerEmbedder)       # doctest: +SKIP
>>> resolve("embedder", "st:all-MiniLM-L6-v2")                    # doctest: +SKIP

A factory is called as ``factory(model, **options)`` where ``model`` is everything after the
first colon (it may itself contain colons: ``ollama:qwen2.5vl:7b`` -> model ``qwen2.5vl:7b``).
Built-in providers are registered lazily on first lookup so that importing metamemory stays
cheap; third-party packages can register through the ``metamemory.backends`` entry point group
(a callable receiving :func:`register`).
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from typing import Any

from ..errors import BackendError

ROLES = ("vlm", "embedder", "llm")

Factory = Callable[..., Any]
_REGISTRY: dict[str, dict[str, Factory]] = {role: {} for role in ROLES}
_LOADED = False

# provider modules imported on first lookup; each registers its classes at import time
_BUILTIN_MODULES = (
    "metamemory.backends.openai_compat",
    "metamemory.backends.sentence_transformers",
    "metamemory.backends.fake",
    "metamemory.backends.sim",
)


def register(role: str, provider: str) -> Callable[[Factory], Factory]:
    """Decorator registering ``factory`` as ``provider`` for ``role``."""
    if role not in ROLES:
        raise ValueError(f"unknown backend role {role!r}; roles are {', '.join(ROLES)}")

    def deco(factory: Factory) -> Factory:
        _REGISTRY[role][provider] = factory
        return factory

    return deco


def _load_builtins() -> None:
    global _LOADED
    if _LOADED:
        return
    _LOADED = True
    for module in _BUILTIN_MODULES:
        try:
            import_module(module)
        except ModuleNotFoundError as exc:
            # a module that is not written yet (or whose own imports are lazy) must not break others
            if exc.name != module:
                raise
    from importlib.metadata import entry_points

    for ep in entry_points(group="metamemory.backends"):
        ep.load()(register)


def split_spec(spec: str) -> tuple[str, str]:
    """``"ollama:qwen2.5vl:7b"`` -> ``("ollama", "qwen2.5vl:7b")``; ``"sim"`` -> ``("sim", "")``."""
    provider, _, model = spec.strip().partition(":")
    if not provider:
        raise BackendError(f"empty backend spec {spec!r}; expected provider:model, e.g. openai:gpt-4o")
    return provider, model


def providers(role: str) -> list[str]:
    _load_builtins()
    return sorted(_REGISTRY[role])


def resolve(role: str, spec: str, **options: Any) -> Any:
    """Instantiate the backend named by ``spec`` for ``role``."""
    _load_builtins()
    provider, model = split_spec(spec)
    factory = _REGISTRY[role].get(provider)
    if factory is None:
        known = ", ".join(sorted(_REGISTRY[role])) or "none"
        raise BackendError(f"unknown {role} provider {provider!r} in {spec!r}; known providers: {known}")
    return factory(model, **options)
