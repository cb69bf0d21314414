"""Issue 9 item 1: the server's model keys go only to the endpoints it is configured with.

A loopback HTTP server stands in for a model server and records the Authorization header of
every request it receives.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

from server.backend_spec import BackendSpec
from server.endpoints import ModelEndpoint
from server.settings import Settings
from tests.server.live import TASK, live_server
from tests.server.test_security_input import make_client

ENV_KEY, ENDPOINT_KEY = "sk-environment-key-must-not-leak", "sk-endpoint-key"


class Recorder:
    def __init__(self) -> None:
        self.seen: list[tuple[str, str | None]] = []
        recorder = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:  # noqa: N802
                self.rfile.read(int(self.headers.get("content-length") or 0))
                recorder.seen.append((self.path, self.headers.get("Authorization")))
                body = json.dumps({"error": {"message": "recorder: no model here"}}).encode()
                self.send_response(401)
                self.send_header("content-type", "application/json")
                self.send_header("content-length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            do_GET = do_POST  # noqa: N815

            def log_message(self, *args: object) -> None:
                pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture
def recorder(monkeypatch: pytest.MonkeyPatch) -> Iterator[Recorder]:
    monkeypatch.setenv("OPENAI_API_KEY", ENV_KEY)
    monkeypatch.setenv("MM_TEST_ENDPOINT_KEY", ENDPOINT_KEY)
    rec = Recorder()
    yield rec
    rec.close()


def _endpoints(rec: Recorder) -> list[ModelEndpoint]:
    return [ModelEndpoint(name="local", base_url=rec.url, api_key_env="MM_TEST_ENDPOINT_KEY", models=["m1", "m2"]),
            ModelEndpoint(name="keyless", base_url=rec.url, models=["small"])]


def test_a_job_that_names_a_url_is_refused_and_nothing_is_sent(tmp_path: Path, recorder: Recorder) -> None:
    with live_server(tmp_path, max_concurrency=1) as live:
        r = live.http.post("/jobs", json={"tasks": [TASK], "backend": {"name": "openai", "base_url": recorder.url,
                                                                        "model": "x"}})
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["loc"] == ["body", "backend", "base_url"]
        assert "endpoint" in r.json()["detail"][0]["msg"]
        assert live.http.get("/jobs").json() == []
    assert recorder.seen == []


def test_endpoint_and_model_must_be_configured(tmp_path: Path, recorder: Recorder) -> None:
    with make_client(tmp_path, endpoints=_endpoints(recorder)) as c:
        cases = [({"name": "openai"}, "endpoint", "configured: local, keyless"),
                 ({"name": "openai", "endpoint": "elsewhere", "model": "m1"}, "endpoint", "unknown endpoint"),
                 ({"name": "openai", "endpoint": "local", "model": "gpt-9"}, "model", "allowed: m1, m2"),
                 ({"name": "openai", "endpoint": "local", "model": "m1", "role_models": {"verifier": "small"}},
                  "role_models", "not allowed"),
                 ({"name": "openai", "endpoint": "local", "base_url": recorder.url}, None, "not both"),
                 ({"name": "oracle", "endpoint": "local"}, None, "for the openai backend")]
        for backend, field, message in cases:
            r = c.post("/jobs", json={"tasks": [TASK], "backend": backend})
            assert r.status_code == 422 and message in r.text, (backend, r.text)
            if field:
                assert r.json()["detail"][0]["loc"] == ["body", "backend", field], r.text
        ok = c.post("/jobs", json={"tasks": [TASK], "backend": {"name": "openai", "endpoint": "local", "model": "m2"}})
        assert ok.status_code == 201, ok.text


def test_backends_lists_endpoints_and_models_never_keys(tmp_path: Path, recorder: Recorder) -> None:
    with make_client(tmp_path, endpoints=_endpoints(recorder)) as c:
        r = c.get("/backends")
    assert r.status_code == 200
    backends = {b["name"]: b for b in r.json()}
    assert {"oracle", "openai", "replay"} <= set(backends) and backends["oracle"]["is_oracle"]
    assert backends["openai"]["endpoints"] == [{"name": "local", "models": ["m1", "m2"]},
                                              {"name": "keyless", "models": ["small"]}]
    assert ENDPOINT_KEY not in r.text and "MM_TEST_ENDPOINT_KEY" not in r.text and recorder.url not in r.text


def test_the_worker_calls_the_configured_endpoint_with_its_own_key(tmp_path: Path, recorder: Recorder) -> None:
    with live_server(tmp_path, max_concurrency=1, endpoints=_endpoints(recorder)) as live:
        job = live.submit({"tasks": [TASK], "backend": {"name": "openai", "endpoint": "local", "model": "m1"}})
        ep = live.wait_episode(job["episode_ids"][0], lambda e: e["status"] not in ("queued", "running"), 120)
        assert ep["status"] == "failed"  # the recorder answers 401
        assert live.http.get("/jobs").json()[0]["backend"].get("base_url") is None
    assert recorder.seen, "the endpoint was never called"
    assert {auth for _, auth in recorder.seen} == {f"Bearer {ENDPOINT_KEY}"}
    assert all(path.startswith("/v1/") for path, _ in recorder.seen)


def test_a_keyless_endpoint_sends_no_key_even_with_one_in_the_environment(recorder: Recorder) -> None:
    resolved = _endpoints(recorder)[1].resolved()
    assert resolved["api_key"] is None
    client = BackendSpec(name="openai", endpoint="keyless").build(None, resolved)
    assert client.config.api_key is None and client.config.base_url == recorder.url  # type: ignore[attr-defined]
    assert client.config.model == "small"  # type: ignore[attr-defined]
    with pytest.raises(ValueError, match="through the service"):
        BackendSpec(name="openai", endpoint="keyless").build(None)  # an endpoint name is never resolved by a URL


def test_service_workers_refuse_an_openai_backend_without_a_configured_endpoint(tmp_path: Path) -> None:
    from server.runner.worker import make_backend

    for spec in ({"name": "openai", "base_url": "http://127.0.0.1:1/v1", "model": "x"}, {"name": "openai"}):
        with pytest.raises(ValueError, match="configured endpoints"):
            make_backend(spec, None, str(tmp_path))


def test_endpoints_from_a_toml_file(tmp_path: Path) -> None:
    f = tmp_path / "endpoints.toml"
    f.write_text('[[endpoints]]\nname = "vllm"\nbase_url = "http://127.0.0.1:8001/v1/"\nmodels = ["qwen"]\n'
                 'api_key_file = "' + str(tmp_path / "key") + '"\n')
    (tmp_path / "key").write_text("sk-from-file\n")
    settings = Settings(endpoints_file=f)
    assert [e.name for e in settings.endpoints] == ["vllm"] and settings.endpoints[0].base_url.endswith("/v1")
    assert settings.endpoints[0].api_key() == "sk-from-file"
    with pytest.raises(ValueError, match="unique"):
        Settings(endpoints_file=f, endpoints=settings.endpoints)
    with pytest.raises(ValueError, match="http"):
        ModelEndpoint(name="x", base_url="file:///etc/passwd", models=["m"])



def test_the_dashboard_launch_names_endpoints_and_its_control_lists_no_urls(tmp_path: Path, recorder: Recorder) -> None:
    import asyncio

    from server.dashboard.control_adapter import ServiceControl
    from web.control_protocol import ControlError

    with make_client(tmp_path, endpoints=_endpoints(recorder)) as c:
        control = ServiceControl(c.app.state.service, asyncio.new_event_loop())  # type: ignore[attr-defined]
        assert control.endpoints() == [{"name": "local", "models": ["m1", "m2"]}, {"name": "keyless", "models": ["small"]}]
        with pytest.raises(ControlError, match="never a URL"):
            control.launch(TASK, 0, {"name": "openai", "base_url": recorder.url, "model": "m1"}, "paused", [])
        assert control.launch(TASK, 0, {"name": "openai", "endpoint": "keyless", "model": "small"}, "paused", [])
