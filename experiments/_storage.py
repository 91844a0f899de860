"""Optuna storages for the sweep: opening one, and showing its URL without secrets.

A ``--storage`` value is either an Optuna RDB URL (``postgresql+psycopg2://user:pw@host/db``,
``sqlite:///path``) or a journal file path. URLs are parsed with SQLAlchemy's ``make_url``, the
parser the storage itself uses, so what is hidden is exactly what would be sent as a password:
the password of the user-info part (including one containing ``/`` or a raw ``@``) and every
query parameter whose name says it holds a secret (``?password=...``). A journal file is
checked (and a torn tail repaired) by :mod:`experiments._journal` before Optuna opens it.
"""

from __future__ import annotations

import time
from pathlib import Path

from experiments._cli import UserError
from experiments._journal import check_journal, journal_backend

__all__ = ["SECRET_QUERY_KEYS", "is_url", "make_storage", "redact_text", "redact_url"]

#: Query parameters whose values are hidden (compared in lower case, as substrings).
SECRET_QUERY_KEYS = ("password", "passwd", "pwd", "secret", "token", "sslpassword")

_HIDDEN = "***"


def is_url(storage: str) -> bool:
    """True for a storage URL (``scheme://...``), False for a journal file path."""
    return "://" in str(storage)


def _parse(url: str):
    """SQLAlchemy's URL for ``url``, with a raw ``@`` in the password put back where it belongs.

    ``make_url`` splits the user info at the first ``@``, so ``u:p@ss@host`` parses with host
    ``ss@host``; the host part of a URL never contains ``@``, so the user info ends at the last
    ``@`` before the path. Returns None when ``url`` is not a URL SQLAlchemy can parse.
    """
    from sqlalchemy.engine import make_url

    try:
        parsed = make_url(url)
    except Exception:  # noqa: BLE001 - ArgumentError, ValueError (bad port) ...: not parseable
        return None
    if parsed.host is not None and "@" in parsed.host:
        scheme, _, rest = url.partition("://")
        before_query, mark, query = rest.partition("?")
        credentials, _, location = before_query.rpartition("@")
        user, colon, _password = credentials.partition(":")
        placeholder = f"{user}{':x' if colon else ''}@{location}{mark}{query}"
        try:
            parsed = make_url(f"{scheme}://{placeholder}")
        except Exception:  # noqa: BLE001
            return None
    return parsed


def _secret_keys(parsed) -> list[str]:
    return [k for k in parsed.query if any(s in k.lower() for s in SECRET_QUERY_KEYS)]


def redact_url(url: str) -> str:
    """``url`` with its password and secret query parameters replaced by ``***``.

    A journal file path (not a URL) is returned unchanged. A URL SQLAlchemy cannot parse keeps
    only its scheme and what follows the last ``@`` (everything that could be a credential is
    hidden).
    """
    text = str(url)
    if not is_url(text):
        return text
    parsed = _parse(text)
    if parsed is None:
        scheme, _, rest = text.partition("://")
        before_query = rest.partition("?")[0]
        if "@" not in before_query and "?" not in rest:
            return text
        location = before_query.rpartition("@")[2]
        return f"{scheme}://{_HIDDEN}@{location}" + ("?..." if "?" in rest else "")
    keys = _secret_keys(parsed)
    if keys:
        parsed = parsed.update_query_dict({k: _HIDDEN for k in keys})
    rendered = parsed.render_as_string(hide_password=True)
    return rendered.replace("=%2A%2A%2A", f"={_HIDDEN}")


def _secrets(url: str) -> list[str]:
    """Every string of ``url`` that is, or is part of, a secret (longest first)."""
    from sqlalchemy.engine import make_url

    if not is_url(url):
        return []
    secrets = []
    try:
        raw = make_url(url)
    except Exception:  # noqa: BLE001 - unparseable: everything before the last '@'
        raw = None
    before_query = url.partition("://")[2].partition("?")[0]
    if raw is None or (raw.host is not None and "@" in raw.host):
        password = before_query.rpartition("@")[0].partition(":")[2]
        # the whole password, and the part a naive parser takes for the host
        secrets += [password, password.partition("@")[2]]
    elif raw.password:
        secrets.append(raw.password)
    parsed = _parse(url)
    for key in _secret_keys(parsed) if parsed is not None else []:
        value = parsed.query[key]
        secrets.extend([value] if isinstance(value, str) else list(value))
    return sorted({s for s in secrets if s}, key=len, reverse=True)


def redact_text(text: str, url: str) -> str:
    """``text`` (an error message, a log line) with every secret of ``url`` replaced by ``***``."""
    text = str(text).replace(str(url), redact_url(url))
    for secret in _secrets(str(url)):
        text = text.replace(secret, _HIDDEN)
    return text


def _check_journal_path(path: Path) -> None:
    """Make the journal's directory; refuse a path that is not (or cannot be) a regular file."""
    for parent in reversed(path.parents):
        if parent.exists() and not parent.is_dir():
            raise UserError(
                f"--storage {path}: {parent} is a file, not a directory (expected a journal "
                "file path or a storage URL)"
            )
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(
            f"--storage {path}: cannot make its directory ({err.strerror or err})"
        ) from None
    if path.exists() and not path.is_file():
        kind = "a directory" if path.is_dir() else "not a regular file (a FIFO, a device...)"
        raise UserError(f"--storage {path}: is {kind}; expected a journal file or a URL")


def make_storage(storage: str):
    """An Optuna storage for a URL (RDB) or a journal file path (checked first, see module doc)."""
    import optuna
    from optuna.storages import JournalStorage

    if is_url(storage):
        # Several workers may create the schema of a fresh database at the same moment; the loser
        # of that race sees a duplicate-key error, and simply retries against the finished schema.
        for attempt in range(6):
            try:
                return optuna.storages.RDBStorage(
                    storage, engine_kwargs={"pool_pre_ping": True}, heartbeat_interval=None
                )
            except Exception as exc:  # noqa: BLE001 - turn driver errors into one line
                text = f"{type(exc).__name__} {exc}"
                racing = any(
                    k in text for k in ("duplicate key", "already exists", "IntegrityError")
                )
                if attempt < 5 and racing:
                    time.sleep(0.2 * (attempt + 1))
                    continue
                first_line = (str(exc).splitlines() or [""])[0]
                detail = f"{type(exc).__name__}: {redact_text(first_line, storage)}"
                if isinstance(exc, ImportError):  # Optuna hides which driver is missing
                    detail = f"its database driver is not installed: {exc.__cause__ or exc}"
                    if storage.startswith("postgresql"):
                        detail += (
                            "; use a postgresql+psycopg2:// URL after pip install -e '.[postgres]'"
                        )
                raise UserError(
                    f"--storage {redact_url(storage)}: cannot open the storage ({detail})"
                ) from None
    path = Path(storage)
    _check_journal_path(path)
    check_journal(path)
    return JournalStorage(journal_backend(path))
