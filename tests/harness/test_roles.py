import json

import pytest
from pydantic import ValidationError

from harness.actions import Proposal
from harness.config import Budgets, EpisodeConfig
from harness.roles.base import load_prompt, prompt_version
from harness.roles.planner import Plan
from harness.roles.verifier import Verdict
from harness.safety import SafetyEnvelope


@pytest.mark.parametrize("name", ["planner", "replanner", "executor", "verifier"])
def test_prompts_are_versioned_text_files(name: str) -> None:
    assert prompt_version(name).startswith(f"{name}, version ")
    text = load_prompt(name)
    assert "JSON" in text and "# prompt:" not in text


def test_role_schemas_bound_authority() -> None:
    # The verifier and planner cannot carry actions; the executor's proposal can.
    assert "command" not in Verdict.model_json_schema()["properties"]
    assert "command" not in json.dumps(Plan.model_json_schema()["properties"])
    assert "command" in Proposal.model_json_schema()["properties"]


def test_configs_fail_fast() -> None:
    with pytest.raises(ValidationError, match="unknown ablation"):
        EpisodeConfig(ablations=frozenset({"no-brain"}))
    with pytest.raises(ValidationError):
        Budgets(cycles_per_attempt=0)
    with pytest.raises(ValidationError, match="lower bound"):
        SafetyEnvelope(x_mm=(500.0, 100.0))
    assert EpisodeConfig().budgets.wall_clock_s == 450.0
