"""Signed JSON reports: ``dl report merge`` refuses a shard report it cannot authenticate.

A merged report is only as good as the shard reports it joins, and a shard report is a file
that passes through CI artifacts, other jobs' steps and people's hands.  Flipping an entry's
``"status"`` from ``refuted`` to ``proved`` used to give a green merged report.  So every
report ``dl verify --json`` writes carries a signature::

    "signature": {"alg": "HMAC-SHA256", "key": "<where the key came from>",
                  "key_id": "<first 16 hex digits of SHA-256 of the key>",
                  "mac": "<HMAC-SHA256 of the report's canonical JSON without this field>"}

The key (the threat model, also in docs/ci.md):

* ``DL_REPORT_KEY`` (an environment variable, e.g. a CI secret given to every shard job and
  to the merge job): the key is derived from its value.  Shards on different runners can then
  be merged.
* otherwise the user's proof-cache key (``~/.cache/dl-verify/key``, see
  :mod:`dl.arith.cache`), domain-separated: shards run by one user on one machine merge.

What it promises: a report that ``merge`` accepts was written, byte for byte as far as its
JSON content goes, by a ``dl verify`` (or ``dl report merge``) that held the key.  What it
does not promise: anything about whoever holds the key — a person or a CI step that can read
the secret can sign anything, and the merge does not prove the entries again.  It
re-checks what it can without proving (:mod:`dl.pipeline.merge_checks`): each entry's
problem digest against its problem text, a ``proved`` entry's obligations, and, where the
model file is at hand, the problem against the file's entry at that position.
"""
from __future__ import annotations

import hashlib
import hmac
import json
import os

ALG = "HMAC-SHA256"
ENV = "DL_REPORT_KEY"


def report_key() -> tuple[bytes, str]:
    """(key, where it came from): ``DL_REPORT_KEY`` if set, else the user's cache key."""
    secret = os.environ.get(ENV, "")
    if secret:
        return hashlib.sha256(b"dl-report-key\n" + secret.encode("utf-8", "surrogateescape")
                              ).digest(), ENV
    from dl.arith.cache import load_user_key
    return hmac.new(load_user_key(), b"dl-report-key", hashlib.sha256).digest(), "user"


def _canonical(doc: dict) -> bytes:
    body = {k: v for k, v in doc.items() if k != "signature"}
    return json.dumps(body, sort_keys=True, separators=(",", ":"),
                      ensure_ascii=True).encode("ascii")


def key_id(key: bytes) -> str:
    return hashlib.sha256(b"dl-report-key-id\n" + key).hexdigest()[:16]


def sign(doc: dict) -> dict:
    """``doc`` with its ``"signature"`` (a new dict; the rest unchanged).  Without a key (a
    cache folder that cannot be written and no ``DL_REPORT_KEY``) the report is written
    unsigned, with a warning: ``merge`` will refuse it, nothing else changes."""
    try:
        key, source = report_key()
    except OSError as exc:
        import sys
        print(f"dl: warning: the JSON report is not signed (no key: {exc}); dl report merge "
              f"will refuse it (set {ENV})", file=sys.stderr)
        return dict(doc)
    mac = hmac.new(key, _canonical(doc), hashlib.sha256).hexdigest()
    return {**{k: v for k, v in doc.items() if k != "signature"},
            "signature": {"alg": ALG, "key": source, "key_id": key_id(key), "mac": mac}}


def check(doc: dict, name: str) -> None:
    """Raise ValueError (a message naming ``name``) unless ``doc`` carries a valid signature
    under this run's key."""
    sig = doc.get("signature") if isinstance(doc, dict) else None
    if not isinstance(sig, dict) or not isinstance(sig.get("mac"), str):
        raise ValueError(f"{name}: the report is not signed (written by an older dl, or "
                         f"edited): merge accepts only reports written by dl verify with the "
                         f"same key (docs/ci.md, 'what merge takes on trust')")
    key, source = report_key()
    if sig.get("alg") != ALG:
        raise ValueError(f"{name}: unknown signature algorithm {sig.get('alg')!r}")
    if sig.get("key_id") != key_id(key):
        hint = (f"set {ENV} to one secret in every shard job and in the merge job"
                if source == "user" or sig.get("key") == ENV else
                f"this merge uses {ENV}; the shard did not")
        raise ValueError(f"{name}: the report is signed with another key (key id "
                         f"{str(sig.get('key_id'))[:16]}, this merge's is {key_id(key)}): "
                         f"{hint}")
    mac = hmac.new(key, _canonical(doc), hashlib.sha256).hexdigest()
    if not hmac.compare_digest(mac, sig["mac"]):
        raise ValueError(f"{name}: the report was altered after dl wrote it (its signature "
                         f"does not match its content): merge refuses it")


__all__ = ["sign", "check", "report_key", "key_id", "ENV", "ALG"]
