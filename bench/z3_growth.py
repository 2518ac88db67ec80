"""Why issue 14's two loop goals cannot both hold: z3's own work on the loop's last question.

    .venv/bin/python bench/z3_growth.py

The loop figure of ``bench/speed.py`` (a loop whose body is n assignments ``x:=x+1``,
invariant = postcondition ``x>0``) asks z3, last, the n-equation question

    x_0 > 0 & x_1 = x_0 + 1 & ... & x = x_(n-1) + 1  ->  x + 1 > 0

Issue 14 asks for t(800)/t(400) <= 2.2 *and* z3 >= 30 % of the time at n = 800.  This script
asks that question, written by hand in four SMT-LIB encodings (the nested conjunction that
``dl/arith/z3bridge.py`` emits, the same reversed, equations written the other way round, and
one ``assert`` per hypothesis), each in a fresh context with the oracle's seed, at n = 400,
800 and 1600, and prints z3's step count ("rlimit count", deterministic) and its check time.

If z3's work grows by a factor g per doubling and ours by exactly 2 (linear), then with
o, z = our and z3's time at n = 400:

    t(800)/t(400) = (2o + g z) / (o + z) <= 2.2   needs   z/o <= 0.2 / (g - 2.2)
    z3's share at 800 = g z / (2o + g z)

so the largest z3 share the ratio goal allows is printed below; for g = 4 it is 18 %, under
the 30 % asked.  Nothing here is a test verdict.
"""
from __future__ import annotations

import os
import time

import z3

SIZES = (400, 800, 1600)


def question(n: int, encoding: str) -> str:
    decls = "".join(f"(declare-fun v_x_{i} () Real)\n" for i in range(n)) + \
        "(declare-fun v_x () Real)\n"
    equations = [(f"v_x_{i}", f"v_x_{i - 1}") for i in range(1, n)] + [("v_x", f"v_x_{n - 1}")]
    if encoding == "swapped":
        hyps = [f"(= (+ {old} 1.0) {new})" for new, old in equations]
    else:
        hyps = [f"(= {new} (+ {old} 1.0))" for new, old in equations]
    hyps = ["(> v_x_0 0.0)"] + hyps
    goal = "(> (+ v_x 1.0) 0.0)"
    if encoding == "separate":
        return decls + "".join(f"(assert {h})\n" for h in hyps) + f"(assert (not {goal}))\n"
    if encoding == "reversed":
        hyps = hyps[::-1]
    nested = hyps[-1]
    for h in reversed(hyps[:-1]):
        nested = f"(and {h} {nested})"
    return decls + f"(assert (not (=> {nested} {goal})))\n"


def ask(text: str) -> tuple[str, int, float]:
    ctx = z3.Context()
    solver = z3.Solver(ctx=ctx)
    solver.set("random_seed", 0)
    solver.from_string(text)
    start = time.thread_time()
    verdict = solver.check()
    seconds = time.thread_time() - start
    steps = int(solver.statistics().get_key_value("rlimit count"))
    return str(verdict), steps, seconds


def main() -> None:
    print(f"# z3 {z3.get_version_string()}, load {os.getloadavg()[0]:.1f}")
    growth = []
    for encoding in ("nested (ours)", "reversed", "swapped", "separate"):
        rows = [ask(question(n, encoding.split()[0])) for n in SIZES]
        steps = [s for _, s, _ in rows]
        g = steps[1] / steps[0]
        growth.append(g)
        cells = "  ".join(f"n={n}: {v} {s:>8d} steps {t:6.3f} s" for n, (v, s, t) in zip(SIZES, rows))
        print(f"{encoding:14s} {cells}  steps x{g:.2f} then x{steps[2] / steps[1]:.2f} per doubling")
    g = min(growth)
    if g > 2.2:
        q = 0.2 / (g - 2.2)
        share = g * q / (2 + g * q)
        print(f"z3's work grows at least x{g:.2f} per doubling in every encoding: with our part "
              f"exactly linear, t(800)/t(400) <= 2.2 allows a z3 share of at most "
              f"{100 * share:.1f}% at n=800 (goal >= 30%)")
    else:
        print(f"z3's work grows x{g:.2f} per doubling: both goals can hold")


if __name__ == "__main__":
    main()
