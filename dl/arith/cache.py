"""A proof cache for arithmetic obligations: an unchanged model re-verifies without z3.

Valid answers, and invalid ones with their exactly checked counterexample, are stored (never
"unknown": a timeout may go away), one file per obligation, keyed by the SHA-256 of the
fields :func:`key_fields` composes (the one place the key is made; extend it there):

    format, solver name, solver version with a digest of the bridge's own code (so answers
    from an earlier translation are never reused), the budget (timeout, and whatever budget
    fields the oracle passes, e.g. a resource limit), and the obligation's exact .kyx text

(``parse(pretty(f)) == f``, so the text identifies the formula exactly).  A hit is believed
only if the stored entry names exactly the same fields and carries a valid HMAC-SHA256 under
the **user's** key.

Where things live (why): the key is never read from the cache directory or the project —
an archive shipped with a ``.dl-cache/`` (key file included) would otherwise be "proved" by
its own forged answers.  The key is ``$XDG_CACHE_HOME/dl-verify/key`` (default
``~/.cache/dl-verify/key``), made on first use with mode 0600 in a 0700 folder; a key file
others can read or write is replaced.  Answers live in ``$XDG_CACHE_HOME/dl-verify/answers``
by default (entries are content-addressed, so projects can share them), or in ``--cache DIR``.
A damaged, hand-edited or foreign-key entry fails the check and is ignored — it costs a z3
call, never a wrong "proved".  Whoever can write the user's key file can forge entries: the
cache is a convenience for one's own machine and CI, not a certificate for strangers;
``--recheck`` and ``--no-cache`` never read it.
"""
from __future__ import annotations

import hashlib
import hmac
import json
import os
import secrets
import stat
from pathlib import Path

from dl.records import record

FORMAT = 2


def user_cache_home() -> Path:
    """``$XDG_CACHE_HOME/dl-verify`` (an absolute XDG_CACHE_HOME only, as the spec says),
    else ``~/.cache/dl-verify``."""
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if xdg and os.path.isabs(xdg) else Path.home() / ".cache"
    return base / "dl-verify"


def default_answers_dir() -> Path:
    return user_cache_home() / "answers"


def key_fields(text: str, solver: str, version: str, timeout: float, **budget) -> dict:
    """Everything an answer depends on.  ``budget`` takes further limits the oracle applies
    (e.g. ``rlimit=...``); each is part of the key and checked on every hit."""
    fields = {"format": FORMAT, "solver": solver, "version": version, "timeout": timeout}
    for k in sorted(budget):
        if k in fields or k in ("obligation", "key", "mac", "status"):
            raise ValueError(f"cache key field {k!r} is reserved")
        fields[k] = budget[k]
    fields["obligation"] = text
    return fields


def _digest(fields: dict) -> str:
    return hashlib.sha256(("dl-proof-cache\n" + json.dumps(fields, sort_keys=True))
                          .encode()).hexdigest()


@record
class CacheStats:
    hits: int
    misses: int
    stored: int
    rejected: list[str]               # files that failed the integrity check

    failed: list[str]                 # why an answer could not be stored (the first only)

    def __init__(self, hits: int = 0, misses: int = 0, stored: int = 0,
                 rejected: list[str] | None = None) -> None:
        self.hits = hits
        self.misses = misses
        self.stored = stored
        self.rejected = [] if rejected is None else rejected
        self.failed = []


def load_user_key(home: Path | None = None, notes: list[str] | None = None) -> bytes:
    """The user's HMAC key (made on first use, 0600 in a 0700 folder).  ``notes`` receives a
    warning when an existing key file is replaced (damaged, or others could read or write it:
    the answers stored under it are then re-proved)."""
    home = home or user_cache_home()
    home.mkdir(mode=0o700, parents=True, exist_ok=True)
    try:
        os.chmod(home, stat.S_IMODE(home.stat().st_mode) & ~0o077)
    except OSError:
        pass
    path = home / "key"
    key = _read_key(path)
    if key is not None:
        return key
    # no key, a damaged one, or one that others can read or write: a fresh key (old entries
    # then fail their check and are re-proved)
    if notes is not None and os.path.lexists(path):
        notes.append(f"the proof cache key {path} was damaged, not yours, or readable or "
                     f"writable by others: replaced by a fresh key (the answers stored under "
                     f"the old one are re-proved)")
    key = secrets.token_bytes(32)
    tmp = home / f"key.{os.getpid()}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(key.hex())
    except OSError:                   # a full disk: no half-written key left behind
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    try:
        os.link(tmp, path)            # first writer wins when several runs start at once
        os.unlink(tmp)
        return key
    except FileExistsError:
        theirs = _read_key(path)
        if theirs is not None:
            os.unlink(tmp)
            return theirs
    except OSError:
        pass                          # no hard links here: replace
    os.replace(tmp, path)
    return key


def _read_key(path: Path) -> bytes | None:
    """The key in ``path`` if it is a private, well-formed key of this user, else None."""
    try:
        st = path.stat()
        if st.st_mode & 0o077 == 0 and (not hasattr(os, "getuid") or st.st_uid == os.getuid()):
            key = bytes.fromhex(path.read_text().strip())
            if len(key) == 32:
                return key
    except (OSError, ValueError):
        pass
    return None


#: an entry is a few hundred bytes; anything far larger is not one of ours
MAX_ENTRY_BYTES = 1 << 20

_OPEN_FLAGS = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)


def _read_bytes(path: str) -> bytes:
    """The file's bytes by ``os.open``/``os.read``: ``open()`` adds a buffered reader, an
    ``isatty`` and two ``fstat`` calls, about 60 against 21 us per entry measured (a warm
    ``--all`` reads 1,129 entries).  Only a regular file of at most ``MAX_ENTRY_BYTES`` is
    read (opened without blocking: a FIFO put in the cache must not hang the run; a symlink
    to /dev/zero must not fill the memory): anything else raises ``OSError``."""
    fd = os.open(path, _OPEN_FLAGS)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_ENTRY_BYTES:
            raise OSError(f"{path}: not a cache entry (not a regular file, or too large)")
        chunks = [os.read(fd, 1 << 16)]
        total = len(chunks[0])
        while chunks[-1]:
            chunks.append(os.read(fd, 1 << 16))
            total += len(chunks[-1])
            if total > MAX_ENTRY_BYTES:
                raise OSError(f"{path}: not a cache entry (too large)")
    finally:
        os.close(fd)
    return b"".join(chunks)


class ProofCache:
    """Answers in ``directory`` (default: the user's answers folder), authenticated with the
    user's key — never with anything found in ``directory``.  ``read=False`` (``--recheck``)
    stores fresh answers but never believes a stored one."""

    def __init__(self, directory: Path | str | None = None, *, read: bool = True,
                 key: bytes | None = None):
        self.dir = Path(directory) if directory is not None else default_answers_dir()
        self.dir.mkdir(parents=True, exist_ok=True)
        self._dirname = os.fspath(self.dir)
        self.read = read
        self.stats = CacheStats()
        self.notes: list[str] = []          # warnings for the user (a replaced key)
        self._key = key if key is not None else load_user_key(notes=self.notes)
        self._writable = True

    @staticmethod
    def key_for(text: str, solver: str, version: str, timeout: float, **budget) -> str:
        return _digest(key_fields(text, solver, version, timeout, **budget))

    def _mac(self, record: dict) -> str:
        body = dict(record)             # (json.dumps sorts the keys; no sorted copy needed)
        body.pop("mac", None)
        # hashlib.sha256, not the name "sha256": a name is looked up in OpenSSL on every call
        # (hmac.digest(..., "sha256") measured twice as dear as this)
        return hmac.new(self._key, json.dumps(body, sort_keys=True).encode(),
                        hashlib.sha256).hexdigest()

    def _file(self, key: str) -> str:
        """Where the entry ``key`` is kept, as a string (a warm run looks up thousands:
        pathlib costs more than reading the file)."""
        return os.path.join(self._dirname, key[:2], key + ".json")

    def _path(self, key: str) -> Path:
        return Path(self._file(key))

    def lookup(self, text: str, solver: str, version: str, timeout: float,
               **budget) -> dict | None:
        """The stored answer for exactly this obligation, solver, version and budget:
        ``{"status": "valid"|"invalid", "counterexample": {...}}``, or None."""
        if not self.read:
            self.stats.misses += 1
            return None
        expected = key_fields(text, solver, version, timeout, **budget)
        key = _digest(expected)
        path = self._file(key)
        try:
            record = json.loads(_read_bytes(path))
        except FileNotFoundError:
            self.stats.misses += 1
            return None
        except (OSError, ValueError):
            self.stats.rejected.append(str(path))
            self.stats.misses += 1
            return None
        ok = isinstance(record, dict) and record.get("key") == key \
            and all(k in record and record[k] == v for k, v in expected.items()) \
            and record.get("status") in ("valid", "invalid") \
            and isinstance(record.get("counterexample", {}), dict) \
            and isinstance(record.get("mac"), str) \
            and hmac.compare_digest(record["mac"], self._mac(record))
        if not ok:
            self.stats.rejected.append(str(path))
            self.stats.misses += 1
            return None
        self.stats.hits += 1
        return {"status": record["status"], "counterexample": record.get("counterexample", {})}

    def store(self, text: str, solver: str, version: str, timeout: float, seconds: float,
              status: str = "valid", counterexample: dict | None = None, **budget) -> None:
        if status not in ("valid", "invalid"):
            return
        record = key_fields(text, solver, version, timeout, **budget)
        key = _digest(record)
        record.update({"key": key, "status": status,
                       "counterexample": dict(counterexample or {}),
                       "seconds": round(seconds, 6)})
        record["mac"] = self._mac(record)
        if not self._writable:
            return
        path = self._path(key)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp.write_text(json.dumps(record, indent=1))
            os.replace(tmp, path)          # atomic: a reader sees the old or the new file
        except OSError as exc:
            # a read-only, full or foreign cache folder, a directory where the entry goes:
            # the answer is still the answer; only keeping it failed (said once, then no
            # more attempts in this process)
            try:
                tmp.unlink()
            except OSError:
                pass
            self._writable = False
            self.stats.failed.append(f"{exc.strerror or exc}: {exc.filename or path}")
            return
        self.stats.stored += 1
