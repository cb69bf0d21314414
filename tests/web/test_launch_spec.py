from server.backend_spec import BackendSpec
from web.operator_panel import launch_spec


def test_oracle_fields_only_for_the_oracle() -> None:
    spec = launch_spec(task="put_mug_on_plate", seed=3, backend="oracle", clock="paused", latency_ms=276,
                       noise=" wrong_target=0.2 ", base_url="http://x/v1", model="m", ablations=["no-monitor"])
    assert spec["backend"] == {"name": "oracle", "oracle_latency_ms": 276, "oracle_noise": "wrong_target=0.2"}
    assert spec["ablations"] == ["no-monitor"] and spec["seed"] == 3
    BackendSpec.model_validate(spec["backend"])


def test_openai_fields_only_for_openai() -> None:
    spec = launch_spec(task="t", seed=0, backend="openai", clock="realtime", latency_ms=50, noise="x=1",
                       base_url="http://127.0.0.1:8001/v1", model="qwen")
    assert spec["backend"] == {"name": "openai", "base_url": "http://127.0.0.1:8001/v1", "model": "qwen"}
    BackendSpec.model_validate(spec["backend"])
    assert launch_spec(task="t", seed=0, backend="openai", clock="paused")["backend"] == {"name": "openai"}
