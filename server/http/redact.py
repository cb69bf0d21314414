"""Tokens never reach a log: a filter that blanks `token=` (and similar) query values in every
record the server process writes (uvicorn's access and error logs print request URLs, the
WebSocket's included)."""

from __future__ import annotations

import logging
import re

SECRET_QUERY = re.compile(r"(?i)([?&;](?:token|access_token|api_key|key)=)[^&#\s\"']*")
REDACTED = "REDACTED"


def redact(text: str) -> str:
    return SECRET_QUERY.sub(lambda m: m.group(1) + REDACTED, text)


class RedactTokens(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.msg, str):
            record.msg = redact(record.msg)
        if isinstance(record.args, tuple):
            record.args = tuple(redact(a) if isinstance(a, str) else a for a in record.args)
        elif isinstance(record.args, dict):
            record.args = {k: redact(v) if isinstance(v, str) else v for k, v in record.args.items()}
        return True


_FILTER = RedactTokens()


def install() -> None:
    """Redact every log record this process makes (idempotent).

    Logger filters see only records logged on that very logger, not those propagated from its
    children, so the redaction wraps the record factory: every logger, whatever its handlers.
    """
    factory = logging.getLogRecordFactory()
    if getattr(factory, "redacts_tokens", False):
        return

    def make_record(*args: object, **kwargs: object) -> logging.LogRecord:
        record = factory(*args, **kwargs)
        _FILTER.filter(record)
        return record

    make_record.redacts_tokens = True  # type: ignore[attr-defined]
    logging.setLogRecordFactory(make_record)
