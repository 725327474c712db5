"""Storage URLs: where the URL comes from, its secrets masked, the driver it gets."""

import urllib.parse
import warnings
from pathlib import Path
from typing import Any

import optuna

from lidartune_ros.errors import LidartuneError

STORAGE_ENV = 'LIDARTUNE_STORAGE'  # the storage URL, kept off command lines and out of nodes
SECRET_WORDS = ('password', 'passwd', 'pwd', 'secret', 'token')  # in a query parameter's name
MASK = '***'
HEARTBEAT_S = 5  # a running trial's heartbeat period [s]
GRACE_S = 20  # a trial without a heartbeat this long [s] is failed and retried


def make_storage(url: str, create: bool = True) -> optuna.storages.BaseStorage:
    """RDB storage (SQLite, PostgreSQL, MySQL) or ``journal:///path`` (Optuna's journal file),
    with heartbeats: a dead worker's trial is failed after ``GRACE_S`` and retried.
    ``create`` False: a SQLite or journal file that is not there is a LidartuneError (opening
    it would leave an empty one behind)."""
    if not create and (missing := _missing_file(url)):
        raise LidartuneError(f'no study storage at {missing}')
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', optuna.exceptions.ExperimentalWarning)
        retry = optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=3)
    if url.startswith('journal:///'):
        from lidartune_ros.journal_heartbeat import JournalWithHeartbeats
        return JournalWithHeartbeats(Path(url[len('journal:///'):]), HEARTBEAT_S, GRACE_S,
                                     retry)
    kwargs = {}
    if url.startswith('sqlite'):
        kwargs = {'connect_args': {'timeout': 60}}
        _sqlite_wal()
    url = driver_url(url)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', optuna.exceptions.ExperimentalWarning)
        return optuna.storages.RDBStorage(
            url, engine_kwargs=kwargs, heartbeat_interval=HEARTBEAT_S, grace_period=GRACE_S,
            heartbeat_stale_trial_callback=retry)


def _sqlite_wal() -> None:
    """SQLite files in write-ahead-log mode, synced at checkpoints, not at each of the ~30
    commits of a trial (10 ms each here): a crash or a kill loses nothing, a power cut at
    most the last commits, and the file stays consistent (sqlite.org/wal.html). Listened
    for on every engine: RDBStorage connects inside its constructor, before its own engine
    could be given a listener."""
    from sqlalchemy import event
    from sqlalchemy.engine import Engine

    if event.contains(Engine, 'connect', _wal_on_connect):
        return
    event.listen(Engine, 'connect', _wal_on_connect)


def _wal_on_connect(connection: Any, _record: Any) -> None:
    if type(connection).__module__.startswith('sqlite3'):
        cursor = connection.cursor()
        cursor.execute('PRAGMA journal_mode=WAL')
        cursor.execute('PRAGMA synchronous=NORMAL')
        cursor.close()


def sqlite_url(path: Path) -> str:
    """``sqlite:///PATH``, the path quoted (``?``, ``#`` or ``%`` in a folder's name)."""
    from sqlalchemy.engine import URL  # noqa: PLC0415 - 0.3 s, only where a URL is
    return URL.create('sqlite', database=str(path)).render_as_string()


def storage_file(url: str) -> Path | None:
    """The file a SQLite or journal ``url`` keeps its study in (the URL's quoting undone),
    or None (a database server, SQLite in memory)."""
    if url.startswith('journal:///'):
        return Path(url[len('journal:///'):])
    parsed = _parsed(url) if url.startswith('sqlite') else None
    if parsed is None or parsed.database in (None, '', ':memory:'):
        return None
    return Path(parsed.database)


def _missing_file(url: str) -> str:
    """The file a SQLite or journal ``url`` names when it does not exist, else ''."""
    path = storage_file(url)
    return str(path) if path is not None and not path.is_file() else ''


def mask_url(url: str) -> str:
    """``url`` with its password and every query parameter that names a secret
    (``sslpassword=``, ``token=``, ...) as ``***``, from the URL as SQLAlchemy parses it; a
    URL it cannot parse keeps only its scheme."""
    if url.startswith('journal:///') or '://' not in url and ':' not in url:
        return url
    parsed = _parsed(url)
    if parsed is None:
        return f'{url.split(":", 1)[0]}:{MASK}'
    hidden = 'LIDARTUNEMASKED'  # rendered as it is, then shown as ***
    query = {key: hidden if _secret(key) else value for key, value in parsed.query.items()}
    return parsed.set(query=query).render_as_string(hide_password=True).replace(hidden, MASK)


def scrub(text: str, url: str) -> str:
    """``text`` (an error message, a log line) without any secret of ``url``: the URL
    masked, each secret as ``***``, as given and percent-encoded."""
    text = text.replace(url, mask_url(url))
    parsed = _parsed(url)
    if parsed is None:  # not a URL: what stands between its last ':' and '@' may be one
        userinfo = url.split(':', 1)[-1].rpartition('@')[0]
        secrets = [userinfo.rpartition(':')[2]] if userinfo else []
    else:
        secrets = [str(parsed.password)] if parsed.password else []
        secrets += [str(v) for key, values in parsed.query.items() if _secret(key)
                    for v in ([values] if isinstance(values, str) else values)]
    for secret in secrets:
        for form in {secret, urllib.parse.quote(secret, safe=''), urllib.parse.quote(secret)}:
            if form:
                text = text.replace(form, MASK)
    return text


def _secret(name: str) -> bool:
    return any(word in name.lower() for word in SECRET_WORDS)


def _parsed(url: str):
    from sqlalchemy.engine import make_url  # noqa: PLC0415 - 0.3 s, only where a URL is
    try:
        return make_url(url)
    except Exception:  # noqa: BLE001 - sqlalchemy's ArgumentError and the like
        return None


def driver_url(url: str) -> str:
    """``postgresql://`` on the installed driver: SQLAlchemy 2.1 takes psycopg 3 for it, the
    lock file installs psycopg2, so the documented form is mapped to ``postgresql+psycopg2``
    unless psycopg 3 is there. Explicit drivers (``postgresql+...://``) stay as given."""
    if not url.startswith('postgresql://'):
        return url
    try:
        import psycopg  # noqa: F401 - SQLAlchemy's default driver for postgresql://
    except ImportError:
        return 'postgresql+psycopg2://' + url[len('postgresql://'):]
    return url
