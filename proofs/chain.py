"""Proof of a generated chain model (``dl chain N -o models/chain.kyx``): a leader and N followers.

The proof is generated for the N of the model in hand (read off its variables), and for the
follower it is made of: a chain of section-5 followers (``dl chain N``) is proved by
``dl/chain/proof.py`` (for students: ``docs/chain.md``), a chain of 2D followers
(``dl chain N --follower 2d``, recognised by the followers' headings ``fdx1, ...``) by
``proofs/chain2d.py``.  With this file, a model written to ``models/chain.kyx`` is proved by
``dl verify chain`` and explained by ``dl explain chain``.
"""
from __future__ import annotations

from pathlib import Path

from dl.chain.proof import prove as prove_chain
from dl.semantics import free_vars
from dl.tactics.core import ProofSession
from dl.verify import load_proof_module


def prove(s: ProofSession) -> None:
    names = free_vars(s.sequent(s.goals()[0]).succ[0])
    if "fdx1" in names:
        load_proof_module(Path(__file__).with_name("chain2d.py")).prove(s)
    else:
        prove_chain(s)
