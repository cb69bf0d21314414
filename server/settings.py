"""The service's one settings object: flags and `MOTORMIND_*` environment variables."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from server.endpoints import ModelEndpoint, check_unique, load_file

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")


class Settings(BaseSettings):
    """Everything `motormind serve` can be told; each field reads `MOTORMIND_<NAME>`."""

    model_config = SettingsConfigDict(env_prefix="MOTORMIND_", extra="ignore", validate_default=True)

    host: str = Field(default="127.0.0.1", description="address the API binds to")
    port: int = Field(default=8000, ge=0, le=65535, description="API port (0: pick a free one)")
    dashboard_port: int = Field(default=8080, ge=0, le=65535, description="viser dashboard port (loopback only)")
    data_dir: Path = Field(default=Path(".motormind"), description="where the SQLite database and logs live")
    db: str | None = Field(default=None, description="SQLAlchemy URL; default: SQLite (WAL) in data_dir")
    operator_token: SecretStr | None = Field(default=None, description="bearer token with full control")
    viewer_token: SecretStr | None = Field(default=None, description="bearer token that may read and stop")
    allowed_origins: list[str] = Field(default_factory=list, description="extra browser Origins accepted "
                                       "(WebSocket and state-changing requests), e.g. https://robots.example.org")
    allowed_hosts: list[str] = Field(default_factory=list, description="Host names the service answers to besides "
                                     "the loopback names and a specific bind address (DNS-rebinding guard)")
    max_concurrency: int = Field(default=2, ge=0, le=64, description="episodes run at once (0: queue only)")
    max_body_bytes: int = Field(default=64 * 1024, ge=1024, description="largest accepted request body")
    ws_max_pending: int = Field(default=2000, ge=1, description="undelivered events before a client is closed")
    frame_min_interval_s: float = Field(default=0.5, ge=0, description="stored keyframes per camera at most this often")
    ws_compression: bool = Field(default=False, description="permessage-deflate on WebSockets (JPEG frames do not "
                                 "compress; it costs CPU per client)")
    dashboard: bool = Field(default=True, description="start the viser dashboard beside the API")
    max_episodes_per_job: int = Field(default=500, ge=1, le=10_000, description="episodes one job may hold")
    max_queued_episodes: int = Field(default=2000, ge=1, description="episodes waiting to run over all jobs")
    endpoints: list[ModelEndpoint] = Field(default_factory=list, description="model endpoints jobs may name "
                                           "(JSON list; see server/endpoints.py)")
    endpoints_file: Path | None = Field(default=None, description="TOML or JSON file of model endpoints")
    robot: str = Field(default="sim", description="what episodes run on: 'sim' (MuJoCo) or 'xarm:CONFIG' (the real "
                       "xArm6 of a hardware config file: one episode at a time, the operator marks outcomes)")

    @field_validator("robot")
    @classmethod
    def _robot(cls, v: str) -> str:
        kind, sep, path = v.partition(":")
        if v == "sim" or (kind == "xarm" and sep and path.strip()):
            return v
        raise ValueError(f"expected 'sim' or 'xarm:CONFIG' (a hardware config file), got {v!r}")

    @field_validator("operator_token", "viewer_token")
    @classmethod
    def _empty_is_none(cls, v: SecretStr | None) -> SecretStr | None:
        return None if v is None or not v.get_secret_value() else v

    @model_validator(mode="after")
    def _load_endpoints(self) -> Settings:
        if self.endpoints_file is not None:
            self.endpoints = [*self.endpoints, *load_file(self.endpoints_file)]
        check_unique(self.endpoints)
        return self

    def endpoint(self, name: str) -> ModelEndpoint | None:
        return next((e for e in self.endpoints if e.name == name), None)

    @property
    def db_url(self) -> str:
        return self.db or f"sqlite:///{(self.data_dir / 'motormind.db').resolve()}"

    @property
    def arm_config(self) -> Path | None:
        """The real arm's hardware config file (`--robot xarm:CONFIG`), None on the simulator."""
        return Path(self.robot.partition(":")[2]).resolve() if self.robot.startswith("xarm:") else None

    def robot_spec(self) -> dict[str, str] | None:
        """What the workers are told to run on: None (the simulator) or the real arm's config."""
        config = self.arm_config
        return None if config is None else {"kind": "xarm", "config": str(config)}

    @property
    def auth_enabled(self) -> bool:
        return self.operator_token is not None or self.viewer_token is not None

    @property
    def loopback(self) -> bool:
        return self.host in LOOPBACK_HOSTS
