"""Keep API keys out of every message, log record, repr and saved exchange.

`redact` replaces, wherever they occur in a text:

* the current values of ``GOOGLE_API_KEY`` / ``GEMINI_API_KEY`` (and any value given to
  `register_secret`), whatever the text's source (a server that echoes the key back, an SDK
  message, a proxy's error page);
* anything shaped like a Google API key (``AIza`` + 35 characters);
* the value after ``key=``, ``api_key:`` / ``"apiKey": "..."`` or ``x-goog-api-key:``
  (also when the quotes around it are JSON-escaped, ``key=\\"...\\"``; the value replaced never
  takes in a backslash or a quote, so text inside a JSON string stays a valid JSON string).

`RedactingFilter` applies it to log records; the errors of `joinjax.vlm.errors` apply it to
their messages, and `Exchange.save` to each value of the file it writes (`redact_tree`).
`redact_secrets` replaces only the first two kinds, the values that are known or shaped to be
keys: the parser applies it to the label it reads, which must otherwise keep the model's
words (``"turn the key=clockwise"``).
"""

from __future__ import annotations

import logging
import os
import re
from typing import Any

__all__ = ["REDACTED", "redact", "redact_secrets", "redact_tree", "register_secret", "RedactingFilter",
           "get_logger"]

REDACTED = "[REDACTED]"
#: environment variables whose values are secrets (the SDK's precedence: Google first)
SECRET_ENV_VARS = ("GOOGLE_API_KEY", "GEMINI_API_KEY")
_MIN_SECRET = 8  # shorter values would redact ordinary words

_GOOGLE_KEY = re.compile(r"AIza[0-9A-Za-z_\-]{35}")
_KEY_FIELD = re.compile(
    r"""(?ix)
    ( \bkey= (?:\\?["'])?
    | \bapi[_-]?key (?:\\?["'])? \s* [:=] \s* (?:\\?["'])?
    | x-goog-api-key (?:\\?["'])? \s* [:=] \s* (?:\\?["'])? )
    ( [^\s&"',;}\\]+ )
    """
)
_registered: set[str] = set()


def register_secret(value: str | None) -> None:
    """Redact ``value`` too from now on (e.g. a key given other than through the environment)."""
    if value and len(value.strip()) >= _MIN_SECRET:
        _registered.add(value.strip())


def _secrets() -> list[str]:
    values = {os.environ.get(name, "").strip() for name in SECRET_ENV_VARS} | _registered
    return sorted((v for v in values if len(v) >= _MIN_SECRET), key=len, reverse=True)


def redact_secrets(text: str) -> str:
    """``text`` with the known secret values and Google-key-shaped strings replaced by
    ``[REDACTED]``; other text (``key=clockwise``) is kept."""
    out = text
    for secret in _secrets():
        out = out.replace(secret, REDACTED)
    return _GOOGLE_KEY.sub(REDACTED, out)


def redact(text: object) -> str:
    """``str(text)`` with every secret replaced by ``[REDACTED]``."""
    return _KEY_FIELD.sub(lambda m: m.group(1) + REDACTED, redact_secrets(str(text)))


def redact_tree(value: Any, _depth: int = 0) -> Any:
    """``value`` with `redact` applied to every string in it, mapping keys included (dicts,
    lists and tuples are rebuilt; other values are returned as they are).

    For data that will be serialised (an exchange file): redacting the values, not the
    serialised text, keeps the file valid JSON whatever the pattern replaces. Nesting deeper
    than 64 levels (more than any checked reply holds) is returned unredacted below that level.
    """
    if isinstance(value, str):
        return redact(value)
    if _depth >= 64:
        return value
    if isinstance(value, dict):
        return {redact(k) if isinstance(k, str) else k: redact_tree(v, _depth + 1) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(redact_tree(v, _depth + 1) for v in value)
    return value


class RedactingFilter(logging.Filter):
    """A logging filter that redacts the rendered message (and drops the raw arguments)."""

    def filter(self, record: logging.LogRecord) -> bool:
        try:
            message = record.getMessage()
        except Exception:  # noqa: BLE001 - a bad format string: keep the record as it is
            return True
        clean = redact(message)
        if clean != message or record.args:
            record.msg, record.args = clean, ()
        if record.exc_info and record.exc_info[1] is not None:
            record.exc_text = redact(logging.Formatter().formatException(record.exc_info))
            record.exc_info = None
        return True


_FILTER = RedactingFilter()


def get_logger(name: str) -> logging.Logger:
    """``logging.getLogger(name)`` with the redacting filter attached (once)."""
    logger = logging.getLogger(name)
    if _FILTER not in logger.filters:
        logger.addFilter(_FILTER)
    return logger
