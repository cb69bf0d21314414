"""Schemathesis over the served OpenAPI schema (examples, coverage, fuzzing, stateful): no 5xx."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from tests.server.live import live_server


def test_no_server_errors_anywhere_in_the_schema(tmp_path: Path) -> None:
    exe = shutil.which("schemathesis", path=str(Path(sys.executable).parent)) or shutil.which("schemathesis")
    assert exe, "schemathesis is a dev dependency: pip install -e '.[dev]'"
    with live_server(tmp_path, max_concurrency=0) as live:  # jobs queue but nothing runs
        result = subprocess.run([exe, "run", f"{live.base}/openapi.json", "--checks", "not_a_server_error",
                                 "--max-examples", "30", "--seed", "4", "--request-timeout", "20"],
                                capture_output=True, text=True, timeout=400)
        assert live.http.get("/health").status_code == 200
    assert result.returncode == 0, result.stdout[-6000:] + result.stderr[-2000:]
    assert "passed" in result.stdout
