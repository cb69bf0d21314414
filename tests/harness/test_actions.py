import math

import pytest

from harness.actions import (
    Command,
    GripperAction,
    MoveAction,
    Proposal,
    RotateAction,
    describe_action,
    parse_action,
    parse_proposal,
)
from harness.errors import ActionValidationError


def test_valid_actions_parse_into_their_types() -> None:
    assert isinstance(parse_action({"type": "move", "direction": "left", "distance_mm": 42}), MoveAction)
    assert isinstance(parse_action({"type": "rotate", "axis": "+z", "angle_deg": 15}), RotateAction)
    g = parse_action({"type": "gripper", "state": "close", "width_mm": 30})
    assert isinstance(g, GripperAction) and g.width_mm == 30


@pytest.mark.parametrize(
    ("bad", "fragment"),
    [
        ({"type": "move", "direction": "left", "distance_mm": math.nan}, "distance_mm"),
        ({"type": "move", "direction": "left", "distance_mm": -5}, "greater than 0"),
        ({"type": "move", "direction": "left", "distance_mm": 0}, "greater than 0"),
        ({"type": "move", "direction": "sideways", "distance_mm": 10}, "'forward', 'backward'"),
        ({"type": "move", "distance_mm": 10}, "exactly one of 'direction'"),
        ({"type": "move", "direction": "up", "axis": "+z", "distance_mm": 10}, "exactly one of 'direction'"),
        ({"type": "rotate", "direction": "spin", "angle_deg": 10}, "yaw_left"),
        ({"type": "gripper", "state": "half"}, "'open' or 'close'"),
        ({"type": "wait", "seconds": math.inf}, "finite"),
        ({"type": "teleport"}, "allowed action types"),
        ({"type": "move", "direction": "up", "distance_mm": 10, "speed": 3}, "Extra inputs"),
    ],
)
def test_bad_actions_are_rejected_with_a_correction_message(bad: dict, fragment: str) -> None:
    with pytest.raises(ActionValidationError) as err:
        parse_action(bad)
    assert fragment in str(err.value)


def test_proposal_validation_names_the_failing_action() -> None:
    with pytest.raises(ActionValidationError) as err:
        parse_proposal({"assessment": "x", "command": {"actions": [
            {"type": "move", "direction": "up", "distance_mm": 5},
            {"type": "move", "direction": "up", "distance_mm": -1},
        ]}})
    text = str(err.value)
    assert "command.actions.1" in text and "hint: move needs" in text


def test_empty_command_and_confidence_range_are_rejected() -> None:
    with pytest.raises(ActionValidationError):
        parse_proposal({"assessment": "x", "command": {"actions": []}})
    with pytest.raises(ActionValidationError):
        parse_proposal({"assessment": "x", "confidence": 1.5})


def test_proposal_round_trips_through_json() -> None:
    p = Proposal(assessment="ok", done=True, command=Command(actions=[MoveAction(direction="down", distance_mm=20)]))
    assert parse_proposal(p.model_dump(mode="json")) == p
    assert describe_action(p.command.actions[0]) == "move down 20 mm"  # type: ignore[union-attr]


def test_client_reasks_use_the_same_formatter_with_action_hints() -> None:
    """A schema failure in any client's answer goes back to the model with the allowed values."""
    from harness.vlm.openai_wire import Malformed, parse_answer

    bad = '{"assessment": "go", "command": {"actions": [{"type": "move", "direction": "sideways", "distance_mm": 5}]}}'
    with pytest.raises(Malformed) as info:
        parse_answer(Proposal, bad, "stop")
    text = str(info.value)
    assert "invalid Proposal answer:" in text
    assert "command.actions.0.move" in text and "hint: move needs 'direction' in ['forward'" in text
