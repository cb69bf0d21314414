"""The viser dashboard behind the service: the `Control` adapter it is handed, its start-up, and
the reverse proxy that serves it at `/dashboard/` (the routes are in `server/routes/dashboard.py`)."""

from server.dashboard.control_adapter import ServiceControl
from server.dashboard.launch import start_for

__all__ = ["ServiceControl", "start_for"]
