"""Start the viser dashboard beside the API, handed a `ServiceControl`."""

from __future__ import annotations

import asyncio
import logging
from typing import Any

from server.dashboard.control_adapter import ServiceControl
from server.service import Service

log = logging.getLogger("motormind.dashboard")


def start_for(svc: Service, loop: asyncio.AbstractEventLoop) -> Any:
    """Start the dashboard beside the API (None when the web package is missing)."""
    try:
        from web.dashboard import start_dashboard
    except ImportError as err:
        log.warning("dashboard not started: %s", err)
        return None
    dash = start_dashboard(ServiceControl(svc, loop), port=svc.settings.dashboard_port)
    log.info("dashboard (viser) on 127.0.0.1:%d, served at /dashboard/", dash.port)
    return dash
