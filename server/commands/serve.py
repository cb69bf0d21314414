"""`motormind serve` (the API, job runner and dashboard) and `motormind db upgrade`."""

from __future__ import annotations

import argparse
import importlib.util
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from server.commands.errors import CLIError
from server.settings import Settings

if TYPE_CHECKING:
    from server.store import Store


def register(sub: Any) -> None:
    serve = sub.add_parser("serve", help="run the API server, job runner and dashboard")
    serve.add_argument("--host", help="bind address (default 127.0.0.1; loopback only without tokens)")
    serve.add_argument("--port", type=int, help="API port (default 8000)")
    serve.add_argument("--dashboard-port", type=int, help="viser dashboard port, loopback (default 8080)")
    serve.add_argument("--data-dir", type=Path, help="data directory (default ./.motormind)")
    serve.add_argument("--db", help="database URL (default: SQLite in the data directory)")
    serve.add_argument("--endpoints", dest="endpoints_file", type=Path, metavar="FILE",
                       help="model endpoints jobs may name (TOML or JSON: name, base_url, api_key_env or "
                            "api_key_file, models); keys go only to these URLs")
    serve.add_argument("--max-concurrency", type=int, help="episodes run at once (default 2; 0: queue only)")
    serve.add_argument("--robot", metavar="sim|xarm:CONFIG",
                       help="what episodes run on: 'sim' (default, MuJoCo) or 'xarm:CONFIG', the real xArm6 of a "
                            "hardware config file (one episode at a time; the operator marks each outcome; "
                            "docs/hardware.md)")
    serve.add_argument("--log-level", default="info", choices=("critical", "error", "warning", "info", "debug"))
    serve.set_defaults(handler=cmd_serve)

    db = sub.add_parser("db", help="database maintenance")
    db_sub = db.add_subparsers(dest="db_command", required=True, parser_class=type(db))
    up = db_sub.add_parser("upgrade", help="migrate the database to the latest schema")
    up.add_argument("--data-dir", type=Path, help="data directory (default ./.motormind)")
    up.add_argument("--db", help="database URL (default: SQLite in the data directory)")
    up.set_defaults(handler=cmd_db_upgrade)


def settings_from(args: argparse.Namespace) -> Settings:
    from pydantic import ValidationError

    keys = ("host", "port", "dashboard_port", "data_dir", "db", "max_concurrency", "endpoints_file", "robot")
    overrides = {k: getattr(args, k) for k in keys if getattr(args, k, None) is not None}
    try:
        return Settings(**overrides)
    except ValidationError as err:
        first = err.errors()[0]
        raise CLIError(f"--{'-'.join(str(p) for p in first['loc']).replace('_', '-')}: {first['msg']}") from None


def check_robot(settings: Settings) -> None:
    """`--robot xarm:CONFIG`: the config must load (fail before serving), and say what that means."""
    config = settings.arm_config
    if config is None:
        return
    from hardware.config import load_config
    from hardware.errors import ConfigError
    from server.runner.needs_clear import NeedsClear

    try:
        cfg = load_config(config)
    except ConfigError as err:
        raise CLIError(f"--robot: {err}") from None
    where = "the FAKE controller ([arm] fake = true: testing only)" if cfg.arm.fake else f"the xArm6 at {cfg.arm.ip}"
    print(f"motormind: episodes run on {where}, one at a time; the operator marks each outcome", file=sys.stderr)
    held = NeedsClear(settings.data_dir.resolve()).message(str(config))
    if held:
        print(f"motormind: {held}", file=sys.stderr)


def upgrade_hint(settings: Settings) -> str:
    if settings.db:
        return f"motormind db upgrade --db '{settings.db}'"
    return f"motormind db upgrade --data-dir '{settings.data_dir}'"


@contextmanager
def cli_store(settings: Settings) -> Iterator[Store]:
    """The store of `settings` for a one-shot command (export, fork): an outdated schema is a
    CLIError naming the upgrade command; the engine is disposed afterwards."""
    from server.errors import SchemaOutdated
    from server.store import Store, make_engine, prepare

    engine = make_engine(settings.db_url)
    try:
        try:
            prepare(engine, upgrade_hint(settings))
        except SchemaOutdated as err:
            raise CLIError(str(err)) from None
        yield Store(engine)
    finally:
        engine.dispose()


def cmd_db_upgrade(args: argparse.Namespace) -> int:
    from server.store import head_revision, make_engine, upgrade

    settings = settings_from(args)
    engine = make_engine(settings.db_url)
    upgrade(engine)
    print(f"database {engine.url.render_as_string(hide_password=True)} is at revision {head_revision()}")
    engine.dispose()
    return 0


def cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from server.app import create_app
    from server.errors import SchemaOutdated
    from server.store import make_engine, prepare

    settings = settings_from(args)
    check_robot(settings)
    if not settings.auth_enabled and not settings.loopback:
        print(f"motormind: no MOTORMIND_OPERATOR_TOKEN or MOTORMIND_VIEWER_TOKEN set: binding to 127.0.0.1, "
              f"not {settings.host}", file=sys.stderr)
        settings = settings.model_copy(update={"host": "127.0.0.1"})
    engine = make_engine(settings.db_url)
    store_url = engine.url.render_as_string(hide_password=True)
    try:
        prepare(engine, upgrade_hint(settings))
    except SchemaOutdated as err:
        raise CLIError(str(err)) from None
    finally:
        engine.dispose()
    auth = "tokens required" if settings.auth_enabled else "no tokens set, loopback only"
    print(f"motormind: API on http://{settings.host}:{settings.port} (docs at /docs), auth: {auth}, "
          f"store: {store_url}", file=sys.stderr)
    if not settings.loopback and not settings.allowed_hosts:
        print("motormind: answering only to loopback names and the bind address in the Host header; set "
              "MOTORMIND_ALLOWED_HOSTS='[\"robot-host.example\"]' for the names clients use", file=sys.stderr)
    names = ", ".join(e.name for e in settings.endpoints) or "none (openai jobs are refused; see --endpoints)"
    print(f"motormind: model endpoints: {names}", file=sys.stderr)
    if importlib.util.find_spec("web.dashboard") is None:
        print("motormind: dashboard not available in this build (web.dashboard missing)", file=sys.stderr)
    elif settings.dashboard:
        print(f"motormind: dashboard at http://{settings.host}:{settings.port}/dashboard/"
              f"{'?token=TOKEN' if settings.auth_enabled else ''} (viser on 127.0.0.1:{settings.dashboard_port})",
              file=sys.stderr)
    config = uvicorn.Config(create_app(settings), host=settings.host, port=settings.port, log_level=args.log_level,
                            ws_max_size=1 << 20, timeout_graceful_shutdown=10,
                            ws_per_message_deflate=settings.ws_compression)
    server = uvicorn.Server(config)
    try:
        server.run()
    except OSError as err:
        raise CLIError(f"cannot serve on {settings.host}:{settings.port}: {err}") from None
    return 0 if server.started or not server.should_exit else 1
