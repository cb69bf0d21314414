"""One description of a model backend, shared by `motormind run` and the service's jobs.

Every backend is built through the VLM registry (`harness.vlm.registry`): `openai` and
`replay` are the harness's own, `oracle` is registered by `sim.backends`, and a name is valid
when it is registered. This module imports nothing of the simulator; `server.catalog` loads
sim's registrations when a spec is first checked.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from harness.vlm import RecordingVLM, registry
from harness.vlm.protocol import VLM
from server import catalog
from server.endpoints import ENDPOINT_NAME


def backend_names() -> list[str]:
    """The registered backend names (sim's included)."""
    catalog.load_backends()
    return registry.names()


class BackendSpec(BaseModel):
    """Which backend an episode uses and its settings.

    - `oracle`: privileged simulator state (a test/demo backend, never a VLM result);
      `oracle_noise` like "wrong_target=0.2,premature_done=0.1", `oracle_latency_ms` mean delay;
      `oracle_mode` "perception" (default: boxes from renders, Executor on the harness's target
      estimate) or "privileged" (Executor on true poses).
    - `openai`: an OpenAI-compatible chat-completions server. In the service a job names one of
      the server's configured `endpoint`s and one of its `model`s (see GET /backends); the key
      is the endpoint's, and a URL in a request is refused. `motormind run` may give `base_url`
      for a local run (the key then comes from `OPENAI_API_KEY`).
    - `replay`: play back the model exchanges recorded in `replay_from` (a JSON-lines file).
    `record_to` records every exchange of the episode to a JSON-lines file for later replay.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(default="oracle", examples=["oracle", "openai", "replay"],
                      description="a registered backend (GET /backends)")
    endpoint: str | None = Field(default=None, pattern=ENDPOINT_NAME, examples=["local-vllm"],
                                 description="openai: a model endpoint configured on the server")
    base_url: str | None = Field(default=None, examples=["http://127.0.0.1:8001/v1"],
                                 description="openai, `motormind run` only: the server URL (jobs name an endpoint)")
    model: str | None = Field(default=None, max_length=200, examples=["qwen2.5-vl-7b-instruct"])
    role_models: dict[str, str] = Field(default_factory=dict, examples=[{"motion_supervisor": "small-fast-vlm"}])
    image_max_side: int | None = Field(default=512, ge=32, le=4096)
    oracle_noise: str = Field(default="", max_length=500, examples=["wrong_target=0.2,premature_done=0.1"])
    oracle_latency_ms: float = Field(default=0.0, ge=0.0, le=60000.0)
    oracle_mode: Literal["perception", "privileged"] = "perception"
    replay_from: str | None = None
    record_to: str | None = None

    @field_validator("name")
    @classmethod
    def _registered(cls, v: str) -> str:
        names = backend_names()
        if v not in names:
            raise ValueError(f"unknown backend {v!r}; registered: {', '.join(names)}")
        return v

    @model_validator(mode="after")
    def _settings(self) -> BackendSpec:
        if self.name == "oracle":
            self._oracle_noise()
        if self.name != "openai" and (self.endpoint or self.base_url):
            raise ValueError(f"endpoint and base_url are for the openai backend, not {self.name!r}")
        if self.endpoint and self.base_url:
            raise ValueError("give an endpoint name or a base_url, not both")
        return self

    def _oracle_noise(self) -> str:
        catalog.load_backends()
        return registry.check("oracle", noise=self.oracle_noise, latency_ms=self.oracle_latency_ms, mode=self.oracle_mode)

    def models(self) -> list[str]:
        """Every model this spec names (the main one and the per-role ones)."""
        return ([self.model] if self.model else []) + sorted(set(self.role_models.values()))

    def label(self) -> str:
        if self.name == "oracle":
            noise = self._oracle_noise()
            return f"ORACLE ({self.oracle_mode} mode, simulator state, not a VLM; noise {noise})"
        if self.name == "openai":
            where = f"endpoint {self.endpoint}" if self.endpoint else (self.base_url or "(OPENAI_BASE_URL)")
            return f"openai-compatible {self.model or '(default model)'} at {where}"
        if self.name == "replay":
            return f"replay of {self.replay_from}"
        return registry.info(self.name).description

    def build(self, env: Any, endpoint: dict[str, Any] | None = None) -> VLM:
        """The episode's VLM, through the registry. `endpoint` is the server's resolution of
        `self.endpoint` ({"base_url", "api_key"}); without one, an openai spec may not name an
        endpoint and uses `base_url` or the environment's defaults (a local `motormind run`)."""
        backend: VLM
        if self.name == "openai":
            backend = registry.create("openai", **self._openai_settings(endpoint))
        elif self.name == "replay":
            if not self.replay_from:
                raise ValueError("the replay backend needs replay_from (a recorded episode file)")
            backend = registry.create("replay", path=self.replay_from)
        elif self.name == "oracle":
            backend = registry.create("oracle", env=env, noise=self.oracle_noise, latency_ms=self.oracle_latency_ms,
                                      mode=self.oracle_mode)
        else:
            backend = registry.create(self.name, env=env) if registry.info(self.name).is_oracle \
                else registry.create(self.name)
        if self.record_to:
            backend = RecordingVLM(backend, path=self.record_to)
        return backend

    def _openai_settings(self, endpoint: dict[str, Any] | None) -> dict[str, Any]:
        settings: dict[str, Any] = {"role_models": self.role_models, "image_max_side": self.image_max_side}
        if self.model:
            settings["model"] = self.model
        if endpoint is not None:
            # the configured URL and its own key, or none: never the environment's OPENAI_API_KEY
            settings["base_url"], settings["api_key"] = endpoint["base_url"], endpoint.get("api_key")
            if not self.model and endpoint.get("models"):
                settings["model"] = endpoint["models"][0]
        elif self.endpoint:
            raise ValueError(f"endpoint {self.endpoint!r} is server configuration: run it through the service")
        elif self.base_url:
            settings["base_url"] = self.base_url
        return settings
