import threading

import pytest

from harness.operator import OperatorChannel
from harness.robot import CancelToken


def test_stop_cancels_the_active_batch_and_later_ones() -> None:
    op = OperatorChannel()
    token = CancelToken()
    op.set_active(token)
    op.stop("operator pressed stop")
    assert token.cancelled and token.reason == "operator pressed stop"
    later = CancelToken()
    op.set_active(later)
    assert later.cancelled, "a batch started after a stop must be cancelled at once"


def test_emergency_stop_halts_the_robot_from_the_calling_thread() -> None:
    op = OperatorChannel()
    halted: list[str] = []
    op.bind(lambda: halted.append(threading.current_thread().name))
    t = threading.Thread(target=op.emergency_stop, name="operator")
    t.start()
    t.join()
    assert halted == ["operator"] and op.estopped and op.stop_requested == "emergency stop"


def test_prompt_change_is_queued_and_interrupts() -> None:
    op = OperatorChannel()
    token = CancelToken()
    op.set_active(token)
    op.change_prompt("  put the mug on the plate ")
    assert token.cancelled
    change = op.take_prompt()
    assert change is not None and change.instruction == "put the mug on the plate"
    assert op.take_prompt() is None
    with pytest.raises(ValueError):
        op.change_prompt("   ")
