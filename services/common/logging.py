"""One log format for every service: time, service, level, logger, message (to stderr), with
anything key-shaped redacted (`RedactSecrets`) whatever logger wrote it, uvicorn's included."""

from __future__ import annotations

import logging
import re
import sys

# name=value or name: value for the names secrets travel under (query strings, headers, URLs
# with a password), in any case.
_NAMED = re.compile(r"(?i)(\b(?:x-api-key|api[_-]?key|key|ticket|token|password|secret|auth"
                    r"|authorization|requirepass)\b[\"']?\s*[=:]\s*[\"']?)(?:bearer\s+)?[^\s&\"',;)]+")
_URL_PASSWORD = re.compile(r"(?i)(\b(?:redis|rediss|unix|https?)://[^:/@\s]*:)[^@\s]+@")
REDACTED = "[redacted]"


def redact(text: str, secrets: tuple[str, ...] = ()) -> str:
    """`text` with every named secret value, URL password and each of `secrets` replaced."""
    for secret in secrets:
        if secret:
            text = text.replace(secret, REDACTED)
    text = _URL_PASSWORD.sub(rf"\1{REDACTED}@", text)
    return _NAMED.sub(rf"\1{REDACTED}", text)


class RedactSecrets(logging.Filter):
    """Rewrites each record's message (arguments merged in) without secrets. On the handler, so
    records that propagate from any logger pass through it."""

    def __init__(self, secrets: tuple[str, ...] = ()) -> None:
        super().__init__()
        self.secrets = tuple(sorted(set(secrets), key=len, reverse=True))

    def filter(self, record: logging.LogRecord) -> bool:
        message = record.getMessage()
        clean = redact(message, self.secrets)
        if clean != message:
            record.msg, record.args = clean, None
        if record.exc_info and not record.exc_text:
            record.exc_text = logging.Formatter().formatException(record.exc_info)
        if record.exc_text:
            record.exc_text = redact(record.exc_text, self.secrets)
        return True


def configure_logging(service: str, level: str = "INFO", secrets: tuple[str, ...] = ()) -> None:
    """Log to stderr; `secrets` (the configured API keys, say) are redacted wherever they appear."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(
        f"%(asctime)s {service} %(levelname)s %(name)s: %(message)s", "%Y-%m-%dT%H:%M:%S"))
    handler.addFilter(RedactSecrets(secrets))
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(level.upper())
    # uvicorn's own logging config (applied by any earlier uvicorn.Config in the process) gives its
    # loggers handlers of their own that do not propagate: they would log past the redacting filter.
    for name in ("uvicorn", "uvicorn.error", "uvicorn.access"):
        logger = logging.getLogger(name)
        logger.handlers[:] = []
        logger.propagate = True
    logging.getLogger("httpx").setLevel(logging.WARNING)
