"""`motormind serve` as a process: killed mid-episode and restarted, nothing re-runs on its own."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx

from tests.server.live import SLOW_ORACLE, TASK, free_port, wait_for


def _serve(data_dir: Path, port: int, log: Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    env.pop("MOTORMIND_OPERATOR_TOKEN", None)
    env.pop("MOTORMIND_VIEWER_TOKEN", None)
    cmd = [sys.executable, "-m", "server.cli", "serve", "--host", "0.0.0.0", "--port", str(port),
           "--data-dir", str(data_dir), "--max-concurrency", "1", "--log-level", "warning"]
    return subprocess.Popen(cmd, stdout=log.open("ab"), stderr=subprocess.STDOUT, env=env)


def _up(http: httpx.Client, proc: subprocess.Popen[bytes]) -> None:
    def health() -> int:
        assert proc.poll() is None, "the server exited"
        try:
            return http.get("/health").status_code
        except httpx.TransportError:
            return 0

    wait_for(health, lambda s: s == 200, 60, "the server to answer /health")


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return True
    return "State:\tZ" in state


def test_restart_marks_running_episode_interrupted_and_resume_continues(tmp_path: Path) -> None:
    port, log = free_port(), tmp_path / "serve.log"
    http = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30)
    proc = _serve(tmp_path / "data", port, log)
    try:
        _up(http, proc)
        assert "binding to 127.0.0.1" in log.read_text()  # no tokens: loopback only, and it says so
        job = http.post("/jobs", json={"tasks": [TASK], "seeds": [0, 1], "backend": SLOW_ORACLE}).json()
        first, second = job["episode_ids"]
        running = wait_for(lambda: http.get(f"/episodes/{first}").json(),
                           lambda e: e["status"] == "running" and e["events"] > 5 and e["worker_pid"], 60, "running")
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        wait_for(lambda: _gone(running["worker_pid"]), bool, 10, "the orphaned worker to stop itself")

        proc = _serve(tmp_path / "data", port, log)
        _up(http, proc)
        ep = http.get(f"/episodes/{first}").json()
        assert ep["status"] == "interrupted" and ep["failure"] == "server_restart", ep
        events = http.get(f"/episodes/{first}/events", params={"limit": 5000}).json()["events"]
        assert len(events) >= running["events"] and [e["seq"] for e in events] == list(range(len(events)))
        assert http.get(f"/jobs/{job['id']}").json()["status"] == "interrupted"
        time.sleep(1.5)
        assert http.get(f"/episodes/{second}").json()["status"] == "queued"  # never re-run automatically
        assert http.get("/health").json()["running"] == 0

        resumed = http.post(f"/jobs/{job['id']}/resume")
        assert resumed.status_code == 200, resumed.text
        done = wait_for(lambda: http.get(f"/jobs/{job['id']}").json(), lambda j: j["status"] == "finished", 90,
                        "the resumed job")
        assert done["progress"]["interrupted"] == 1 and done["progress"]["finished"] == 1
        assert http.get(f"/episodes/{first}").json()["status"] == "interrupted"
        assert http.post(f"/jobs/{job['id']}/resume").status_code == 409
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
        http.close()
