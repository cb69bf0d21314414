import pytest
from pydantic import ValidationError

from server.backend_spec import BackendSpec


def test_bad_oracle_noise_is_rejected_when_the_job_is_submitted() -> None:
    with pytest.raises(ValidationError, match="probability"):
        BackendSpec(oracle_noise="wrong_target=1.5")
    with pytest.raises(ValidationError, match="bad oracle noise item"):
        BackendSpec(oracle_noise="gremlins=0.1")
    assert BackendSpec(oracle_noise="wrong_target=0.2,malformed=0.05").oracle_noise


def test_labels_never_hide_the_oracle() -> None:
    assert BackendSpec().label().startswith("ORACLE")
    assert "not a VLM" in BackendSpec(oracle_noise="premature_done=0.1").label()
    assert BackendSpec(name="openai", model="m", base_url="http://h/v1").label() == "openai-compatible m at http://h/v1"
    assert BackendSpec(name="openai", model="m", endpoint="vllm").label() == "openai-compatible m at endpoint vllm"
    with pytest.raises(ValidationError):
        BackendSpec(name="gpt")  # type: ignore[arg-type]


def test_the_registry_is_the_only_path_sim_registers_the_oracle() -> None:
    import subprocess
    import sys

    code = ("import sys, server.schemas, server.backend_spec; "
            "print(sorted(m for m in sys.modules if m == 'sim' or m.startswith('sim.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"  # the job schema module imports nothing of the simulator

    from harness.vlm import registry
    from server.backend_spec import backend_names
    from sim.backends import make_oracle

    assert {"oracle", "openai", "replay"} <= set(backend_names())
    assert registry.info("oracle").is_oracle and registry.create.__module__ == "harness.vlm.registry"
    assert registry._backends["oracle"][1] is make_oracle  # registered by sim, not special-cased in server


def test_backend_spec_builds_whatever_is_registered() -> None:
    from harness.testing import ScriptedVLM
    from harness.vlm import registry

    built: list[dict[str, object]] = []

    def factory(**settings: object) -> ScriptedVLM:
        built.append(settings)
        return ScriptedVLM({})

    registry.register("test-scripted", factory, "a scripted test backend")
    try:
        spec = BackendSpec(name="test-scripted")
        assert isinstance(spec.build(None), ScriptedVLM) and built == [{}]
        assert spec.label() == "a scripted test backend"
        from server import catalog

        assert "test-scripted" in [b["name"] for b in catalog.backends()]
    finally:
        registry.unregister("test-scripted")
    with pytest.raises(ValidationError, match="registered: "):
        BackendSpec(name="test-scripted")
