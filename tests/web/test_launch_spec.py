from server.backend_spec import BackendSpec
from web.operator_panel import launch_spec, model_choices


def test_oracle_fields_only_for_the_oracle() -> None:
    spec = launch_spec(task="put_red_mug_on_plate", seed=3, backend="oracle", clock="paused", latency_ms=276,
                       noise=" wrong_target=0.2 ", endpoint="local", model="m", ablations=["no-monitor"])
    assert spec["backend"] == {"name": "oracle", "oracle_latency_ms": 276, "oracle_noise": "wrong_target=0.2"}
    assert spec["ablations"] == ["no-monitor"] and spec["seed"] == 3
    BackendSpec.model_validate(spec["backend"])


def test_openai_names_a_configured_endpoint_never_a_url() -> None:
    spec = launch_spec(task="t", seed=0, backend="openai", clock="realtime", latency_ms=50, noise="x=1",
                       endpoint="local-vllm", model="qwen")
    assert spec["backend"] == {"name": "openai", "endpoint": "local-vllm", "model": "qwen"}
    BackendSpec.model_validate(spec["backend"])
    assert launch_spec(task="t", seed=0, backend="openai", clock="paused")["backend"] == {"name": "openai"}


def test_the_form_offers_the_servers_endpoint_and_model_pairs() -> None:
    choices = model_choices([{"name": "local-vllm", "models": ["qwen", "llava"]}, {"name": "openai", "models": ["gpt-4o"]}])
    assert choices == {"local-vllm · qwen": ("local-vllm", "qwen"), "local-vllm · llava": ("local-vllm", "llava"),
                       "openai · gpt-4o": ("openai", "gpt-4o")}
    assert model_choices([]) == {}
