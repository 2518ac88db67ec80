"""Arithmetic: the one rule, QE, that asks the oracle (z3) and closes a goal only on validity."""
from __future__ import annotations

from dl.arith import z3bridge
from dl.kernel.proof import ArithmeticCertificate, ArithmeticNotProved, Sequent, rule
from dl.semantics import is_first_order
from dl.syntax import Formula, TrueF

# ───────────────────────────── arithmetic ─────────────────────────────

def arithmetic_obligation(goal: Sequent) -> Formula:
    """The first-order formula QE would ask the oracle about (divisions guarded).

    Formulas that are not first-order are dropped (weakening, which is sound)."""
    ante = [f for f in goal.ante if is_first_order(f)]
    succ = [f for f in goal.succ if is_first_order(f)]
    return z3bridge.guard_divisors(ante, succ)


@rule
def qe(goal: Sequent, timeout: float = z3bridge.DEFAULT_TIMEOUT):
    """Real-arithmetic closure by the oracle.
    ```
      ────────── (QE)    ⋀Γ → ⋁Δ is valid in first-order real arithmetic, every divisor
        Γ ⊢ Δ            nonzero under Γ (the oracle answers unsat for the negation)
    ```
    Formulas that are not first-order are weakened away first."""
    try:
        obligation = arithmetic_obligation(goal)
    except z3bridge.Unsupported as exc:
        answer = z3bridge.OracleAnswer("unknown", 0.0, f"unsupported: {exc}")
        raise ArithmeticNotProved(f"QE: {exc}", TrueF(), answer) from exc
    answer = z3bridge.decide(obligation, timeout)
    if not answer.valid:
        raise ArithmeticNotProved(f"QE: {answer.status}: {answer.reason}", obligation, answer)
    source = "proof cache" if answer.reason == "proof cache" else "solver"
    return (), ArithmeticCertificate(obligation, z3bridge.SOLVER_NAME, z3bridge.SOLVER_VERSION,
                                     answer.seconds, source)
