"""The viser dashboard: scene mirror, camera panels, role log, alerts, operator controls, replay.

It draws only from episode events (`harness.events`) and acts only through the `Control`
protocol it is handed, so it never imports the server or the simulator.
"""

from web.control_protocol import Control, ControlError, Message

__all__ = ["Control", "ControlError", "Message"]
