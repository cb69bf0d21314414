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
    with pytest.raises(ValidationError):
        BackendSpec(name="gpt")  # type: ignore[arg-type]
