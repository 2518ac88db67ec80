"""Proof of the corollary ``models/complete2d_vb.kyx``: models/complete2d.kyx with the
approach bound Vb replaced by V, and the assumption ``lv*ldy >= -Vb`` dropped from the
precondition and the ODE domain — it follows from ``0 <= lv <= V`` and ``|ld| = 1``, so this
theorem covers every leader with speed at most V.

The argument is proofs/complete2d.py's, run with the approach bound V: ``COROLLARY`` is its
design for this model's text.  The only step that changes in substance is cut 2, the
leader's displacement ``ly - Ly >= -V*t``: its derivative condition ``lv*ldy >= -V`` is now
proved from the speed cap and the unit heading instead of being read off the domain.
"""
from __future__ import annotations

from pathlib import Path

from dl.tactics.core import ProofSession
from dl.verify import load_proof_module

_C = load_proof_module(Path(__file__).with_name("complete2d.py"))


def prove(s: ProofSession) -> None:
    _C.prove_with(s, _C.COROLLARY)
