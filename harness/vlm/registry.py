"""A registry of VLM backend factories, by name.

Built in: "openai" (`OpenAIClient`, settings are `OpenAIConfig` fields) and "replay"
(`ReplayVLM`, settings `path=` or `records=` plus its options). Other packages register their
own (sim/ registers its oracle with ``is_oracle=True``)::

    from harness.vlm import registry
    registry.register("oracle", make_oracle, "privileged simulator oracle", is_oracle=True)
    vlm = registry.create("openai", base_url="http://localhost:8000/v1", model="qwen2.5-vl")
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from pydantic import ValidationError

from harness.errors import HarnessError
from harness.vlm.openai_client import OpenAIClient
from harness.vlm.protocol import VLM
from harness.vlm.replay import ReplayVLM

Factory = Callable[..., VLM]
Check = Callable[..., str]


class UnknownBackendError(HarnessError, LookupError):
    """No backend is registered under the requested name; the message lists the valid ones."""


class BackendConfigError(HarnessError, ValueError):
    """A backend factory rejected its settings."""


@dataclass(frozen=True)
class BackendInfo:
    name: str
    description: str
    is_oracle: bool | None = False
    """True for privileged backends, False for models; None when it depends on what is built (a
    replay is an oracle exactly when the recording it plays came from one)."""
    check: Check | None = field(default=None, compare=False, repr=False)


_lock = threading.Lock()
_backends: dict[str, tuple[BackendInfo, Factory]] = {}


def register(name: str, factory: Factory, description: str, is_oracle: bool | None = False, *, replace: bool = False,
             check: Check | None = None) -> None:
    """Register `factory(**settings) -> VLM` under `name`.

    `check(**settings) -> str`, when given, validates settings without building anything (a job
    is checked when it is submitted, long before its backend is built) and describes them in a
    few words; it raises ValueError with the valid options. Registering the same factory again
    is a no-op; a different factory under a taken name raises ValueError unless `replace=True`.
    """
    if not name or not name.strip():
        raise ValueError("a backend needs a non-empty name")
    with _lock:
        existing = _backends.get(name)
        if existing is not None and existing[1] is not factory and not replace:
            raise ValueError(f"a VLM backend named {name!r} is already registered ({existing[0].description})")
        _backends[name] = (BackendInfo(name=name, description=description, is_oracle=is_oracle, check=check), factory)


def unregister(name: str) -> None:
    """Remove a backend (missing names are ignored)."""
    with _lock:
        _backends.pop(name, None)


def available() -> list[BackendInfo]:
    """The registered backends, sorted by name."""
    with _lock:
        return [info for _, (info, _f) in sorted(_backends.items())]


def names() -> list[str]:
    return [info.name for info in available()]


def info(name: str) -> BackendInfo:
    with _lock:
        entry = _backends.get(name)
    if entry is None:
        raise _unknown(name)
    return entry[0]


def check(name: str, **settings: Any) -> str:
    """Validate `settings` for backend `name` without building it; returns their description.

    Raises UnknownBackendError for an unregistered name and BackendConfigError (a ValueError)
    when the backend's check refuses the settings.
    """
    backend_info = info(name)
    if backend_info.check is None:
        return backend_info.description
    try:
        return backend_info.check(**settings)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, HarnessError):
            raise
        raise BackendConfigError(f"bad settings for VLM backend {name!r}: {exc}") from exc


def create(name: str, **settings: Any) -> VLM:
    """Build the backend registered as `name` with `settings`."""
    with _lock:
        entry = _backends.get(name)
    if entry is None:
        raise _unknown(name)
    backend_info, factory = entry
    try:
        backend = factory(**settings)
    except (ValidationError, TypeError, ValueError) as exc:
        if isinstance(exc, HarnessError):
            raise
        raise BackendConfigError(f"bad settings for VLM backend {name!r}: {exc}") from exc
    if backend_info.is_oracle is not None and bool(getattr(backend, "is_oracle", False)) != backend_info.is_oracle:
        raise BackendConfigError(
            f"backend {name!r} was registered with is_oracle={backend_info.is_oracle} "
            f"but its factory built one with is_oracle={getattr(backend, 'is_oracle', None)}"
        )
    return backend


def _unknown(name: str) -> UnknownBackendError:
    valid = ", ".join(names()) or "none registered"
    return UnknownBackendError(f"unknown VLM backend {name!r}; valid names: {valid}")


def _make_openai(**settings: Any) -> VLM:
    return OpenAIClient(**settings)


def _make_replay(path: str | None = None, records: list[dict[str, Any]] | None = None, **options: Any) -> VLM:
    if (path is None) == (records is None):
        raise ValueError("the replay backend needs exactly one of path= or records=")
    if path is not None:
        return ReplayVLM.from_file(path, **options)
    assert records is not None
    return ReplayVLM.from_records(records, **options)


register(
    "openai",
    _make_openai,
    "OpenAI-compatible chat-completions server over HTTP (OpenAI, vLLM, SGLang, Ollama, llama.cpp)",
)
register("replay", _make_replay, "plays back exchanges recorded by RecordingVLM (path= or records=); "
         "an oracle exactly when the recording came from one", is_oracle=None)
