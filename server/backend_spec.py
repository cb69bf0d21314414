"""One description of a model backend, shared by `motormind run` and the service's jobs."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from harness.vlm import OpenAIClient, OpenAIConfig, RecordingVLM, ReplayVLM
from harness.vlm.protocol import VLM
from sim.env import TaskEnv
from sim.errors import SimError
from sim.oracle.noise import OracleNoise

BackendName = Literal["oracle", "openai", "replay"]
BACKEND_NAMES: tuple[str, ...] = ("oracle", "openai", "replay")


class BackendSpec(BaseModel):
    """Which backend an episode uses and its settings.

    - `oracle`: privileged simulator state (a test/demo backend, never a VLM result);
      `oracle_noise` like "wrong_target=0.2,premature_done=0.1", `oracle_latency_ms` mean delay.
    - `openai`: any OpenAI-compatible chat-completions server; the API key comes from the
      environment (`OPENAI_API_KEY`), never from a request body.
    - `replay`: play back the model exchanges recorded in `replay_from` (a JSON-lines file).
    `record_to` records every exchange of the episode to a JSON-lines file for later replay.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: BackendName = "oracle"
    base_url: str | None = Field(default=None, examples=["http://127.0.0.1:8001/v1"])
    model: str | None = Field(default=None, examples=["qwen2.5-vl-7b-instruct"])
    role_models: dict[str, str] = Field(default_factory=dict, examples=[{"motion_supervisor": "small-fast-vlm"}])
    image_max_side: int | None = Field(default=512, ge=32, le=4096)
    oracle_noise: str = Field(default="", examples=["wrong_target=0.2,premature_done=0.1"])
    oracle_latency_ms: float = Field(default=0.0, ge=0.0, le=60000.0)
    replay_from: str | None = None
    record_to: str | None = None

    @field_validator("oracle_noise")
    @classmethod
    def _noise(cls, v: str) -> str:
        try:
            OracleNoise.parse(v)
        except SimError as err:
            raise ValueError(str(err)) from None
        return v

    def label(self) -> str:
        if self.name == "oracle":
            noise = OracleNoise.parse(self.oracle_noise, self.oracle_latency_ms).describe()
            return f"ORACLE (privileged simulator state, not a VLM; noise {noise})"
        if self.name == "openai":
            return f"openai-compatible {self.model or '(default model)'} at {self.base_url or '(OPENAI_BASE_URL)'}"
        return f"replay of {self.replay_from}"

    def build(self, env: TaskEnv) -> VLM:
        backend: VLM
        if self.name == "oracle":
            backend = env.oracle(OracleNoise.parse(self.oracle_noise, self.oracle_latency_ms))
        elif self.name == "openai":
            settings: dict[str, object] = {"role_models": self.role_models, "image_max_side": self.image_max_side}
            if self.base_url:
                settings["base_url"] = self.base_url
            if self.model:
                settings["model"] = self.model
            backend = OpenAIClient(OpenAIConfig(**settings))  # type: ignore[arg-type]
        else:
            if not self.replay_from:
                raise ValueError("the replay backend needs replay_from (a recorded episode file)")
            backend = ReplayVLM.from_file(self.replay_from)
        if self.record_to:
            backend = RecordingVLM(backend, path=self.record_to)
        return backend
