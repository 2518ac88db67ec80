"""SHA-256 for the start-up path: every ``dl verify`` digests each entry's problem, each
planned file and the oracle's own source, so ``import hashlib`` — which loads OpenSSL's
binding (≈ 4 ms) to offer every algorithm — would be paid on every start for this one.

CPython's own SHA-256 module gives the same digest without OpenSSL (``hashlib`` falls back to
it too); where it is missing ``hashlib``'s is used.  ``tests/test_records.py``
compares the two.  This module imports nothing of ``dl``.
"""
from __future__ import annotations

try:
    from _sha256 import sha256                     # CPython 3.10, 3.11
except ImportError:                                 # pragma: no cover - other versions
    try:
        from _sha2 import sha256                    # CPython 3.12 and later
    except ImportError:
        from hashlib import sha256

__all__ = ["sha256"]
