"""dl — a small differential dynamic logic (dL) prover.

Layers, in the order data flows through them:

    dl.parse      .kyx text  -> syntax trees (errors carry file:line:col)
    dl.syntax     immutable terms, formulas, hybrid programs
    dl.semantics  free / bound variables, capture-avoiding substitution
    dl.kernel     sequents, proofs, the rules of dL — the only place a proof is made
    dl.arith      z3 (the arithmetic oracle) and sympy (Lie derivatives, simplification)
    dl.tactics    proof search built from kernel rules: may fail, never unsound
    dl.verify     plan each entry's proof, run it; dl.pipeline.verdict alone says "proved"
    dl.gate       the CI layer: work items by (file, position), shards, jobs, cache, merge
    dl.report     text / JSON renderings of results
"""
__version__ = "0.1.0"

import sys as _sys

if "IPython" in _sys.modules:      # a notebook or IPython: results display as their proof page
    from dl.report import display as _display    # (registers by name; imports nothing of dl)
    _display.register()
