"""Browser-test set-up: Debian's Chromium (installed with apt-get once per machine) and Playwright.

Playwright drives the system Chromium through `executable_path` (never `playwright install`,
which downloads a browser build). A Chromium already on the machine is used as it is
(`$MOTORMIND_CHROMIUM`, `/usr/bin/chromium`, `chromium` or `chromium-browser` on PATH): apt-get
runs only when none is found, so it runs once per machine, not once per test run. Without root
and outside CI the browser tests skip when Chromium is missing; under CI=true a missing browser
is an error, never a skip.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from typing import Any, NoReturn

import pytest

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]
IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")


def _unavailable(why: str) -> NoReturn:
    if IN_CI:
        pytest.fail(f"browser tests cannot run under CI: {why}")
    pytest.skip(why)


def installed_chromium() -> str | None:
    """A Chromium binary already on this machine, or None."""
    candidates = [os.environ.get("MOTORMIND_CHROMIUM", ""), CHROMIUM, shutil.which("chromium") or "",
                  shutil.which("chromium-browser") or ""]
    return next((c for c in candidates if c and os.access(c, os.X_OK)), None)


@pytest.fixture(scope="session")
def chromium_path() -> str:
    found = installed_chromium()
    if found is not None:
        return found
    if os.geteuid() != 0 and not IN_CI:
        pytest.skip(f"{CHROMIUM} is missing and installing it needs root (apt-get install chromium)")
    apt = shutil.which("apt-get")
    if apt is None:
        _unavailable("no apt-get to install chromium with")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    install = [apt, "install", "-y", "-qq", "chromium"]
    done = subprocess.run(install, env=env, capture_output=True, text=True, timeout=900)
    if done.returncode != 0:  # stale or missing package lists: refresh them once and retry
        subprocess.run([apt, "update", "-qq"], check=False, env=env, capture_output=True, timeout=600)
        done = subprocess.run(install, env=env, capture_output=True, text=True, timeout=900)
    found = installed_chromium()
    if done.returncode != 0 or found is None:
        _unavailable(f"apt-get install chromium failed: {done.stderr[-500:]}")
    return found


@pytest.fixture(scope="module")
def browser(chromium_path: str) -> Iterator[Any]:
    # Module scope: Playwright's sync API keeps an asyncio loop running in the main thread while
    # it is open, which breaks `asyncio.run` in any test collected after it.
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("the playwright package is not installed (pip install -e '.[dev]')")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium_path, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()
