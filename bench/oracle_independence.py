"""Do the oracle's answers depend on how z3 contexts are made and shared?  (issue 14)

Every obligation of the corpus is asked several ways, and the answers — verdict,
counterexample, and z3's amount of work (``rlimit count``) — are compared:

  reference   the plain z3 API path (the bridge before its cheaper set-up): a fresh context,
              ``Solver``, seed, set-up, budget, ``parse_smt2_string``, ``add``, ``check``,
              ``model.eval`` of each variable; its model checked exactly as the bridge does
  fresh       the bridge as it is (``z3bridge._ask``: a fresh context per question, made
              ahead by the helper thread), in file order
  fresh-rev   the same, in the reverse order
  shared      one z3 context for every question (``SharedContext`` below: a new solver
              and parser per question in it), in file order
  shared-rev  the same, in the reverse order, in another shared context

``fresh`` must equal ``reference`` and ``fresh-rev`` everywhere: that is what the bridge
promises — except z3's amount of work on questions that run for seconds, which z3 itself does
not repeat (its nonlinear strategy gives sub-strategies wall-clock slices; such cases are
re-asked by the reference path to show it, see ``_only_unrepeatable_work``).  The shared path may become the default only if it equals them everywhere *and*
there is a reason it must (see ``SharedContext``'s docstring for why there is none).

The obligations are the SMT-LIB files ``dl verify --dump-smt DIR`` writes (each names its dL
formula in its second line, and its budget); ``--make-dump`` writes them for every archive
of ``models/`` (with ``models/open/``) and ``tests/corpus/``.

    .venv/bin/python bench/oracle_independence.py --make-dump     # once (~10 min CPU, models/open/)
    .venv/bin/python bench/oracle_independence.py [--dump DIR] [--limit N] [--paths ...]
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

DEFAULT_DUMP = Path(os.environ.get("TMPDIR", "/tmp")) / "dl-oracle-dump"
_RLIMIT = re.compile(r"^\(set-option :rlimit (\d+)\)$", re.M)
_TIMEOUT = re.compile(r"^\(set-option :timeout (\d+)\)$", re.M)


def load() -> str:
    return f"load {os.getloadavg()[0]:.1f}"


def archives() -> list[Path]:
    return sorted([*(ROOT / "models").rglob("*.kyx"), *(ROOT / "tests" / "corpus").rglob("*.kyx")])


def make_dump(dump: Path) -> None:
    dump.mkdir(parents=True, exist_ok=True)
    files = [str(p) for p in archives()]
    print(f"dumping the obligations of {len(files)} archives to {dump} ...", flush=True)
    subprocess.run([sys.executable, str(ROOT / "cli.py"), "verify", "-q", "--no-cache",
                    "--dump-smt", str(dump), *files], cwd=ROOT, stdout=subprocess.DEVNULL)


class Obligation:
    """One dumped question: its dL formula (parsed back from the dump), text and budget."""

    def __init__(self, path: Path):
        from dl.arith import z3bridge
        from dl.parse import parse_formula
        text = path.read_text()
        lines = text.split("\n")
        self.name = path.stem
        self.formula = parse_formula(lines[1][2:])
        self.query = z3bridge._Query(self.formula)
        self.rlimit = int(_RLIMIT.search(text).group(1))
        self.cap = int(_TIMEOUT.search(text).group(1)) / 1000
        body = text[_TIMEOUT.search(text).end() + 1:].removesuffix("(check-sat)\n")
        if body != self.query.text:           # the dump is of another translation
            raise ValueError(f"{path}: the dumped problem is not today's translation of its "
                             f"formula (dumped by another version of the bridge?)")


def answer_tuple(a) -> tuple:
    return (a.status, tuple(sorted(a.counterexample.items())), a.resources)


def ask_bridge(ob: Obligation, solvers=None) -> tuple:
    from dl.arith import z3bridge
    return answer_tuple(z3bridge._ask(ob.formula, ob.query, ob.rlimit, ob.cap,
                                      time.perf_counter(), solvers))


def ask_reference(ob: Obligation) -> tuple:
    """The plain API path, and the bridge's verdict rules applied to what it finds."""
    import z3
    from dl.arith import z3bridge
    from dl.arith.exact import NotEvaluable, eval_formula
    ctx = z3.Context()
    solver = z3.Solver(ctx=ctx)
    solver.set("random_seed", 0)
    solver.num_scopes()
    solver.set("rlimit", ob.rlimit, "timeout", max(1, int(ob.cap * 1000)))
    try:
        solver.add(z3.parse_smt2_string(ob.query.text, ctx=ctx))
        verdict = solver.check()
    except z3.Z3Exception:
        return ("unknown", (), 0)
    used = int(solver.statistics().get_key_value("rlimit count")) \
        if "rlimit count" in solver.statistics().keys() else 0
    if verdict == z3.unsat:
        return ("valid", (), used)
    if verdict == z3.unknown:
        return ("unknown", (), used)
    model = solver.model()
    env = {}
    for name in ob.query.vars:
        v = model.eval(z3.Real(f"v_{name}", ctx), model_completion=True)
        if not z3.is_rational_value(v):
            # irrational: the bridge tries a nearby rational point; let it judge that case
            return ("sat, irrational", (), used)
        env[name] = v.as_fraction()
    try:
        holds = eval_formula(ob.formula, env)
    except (NotEvaluable, RecursionError):
        return ("unknown", (), used)
    if holds:
        return ("unknown", (), used)
    return ("invalid", tuple(sorted((n, z3bridge._show(Fraction(v))) for n, v in env.items())),
            used)


class SharedContext:
    """**For this study only** (never used by ``z3bridge.decide``): every question in one z3
    context, each with a new solver and parser in it.  z3 numbers terms per context and
    reuses the numbers of freed terms (``id_gen`` in ``src/util/id_gen.h``: freed ids are
    handed out again, last freed first), and an SMT-LIB ``(reset)`` through the API does not
    renew the term manager (``cmd_context::reset`` with a manager it does not own), so in a
    shared context the terms of a question get numbers that depend on what was asked before;
    z3's heuristics order by those numbers."""

    def __init__(self) -> None:
        import z3
        self.ctx = z3.Context()

    def take(self):
        from dl.arith import z3bridge
        budget = z3bridge._DEFAULT_BUDGET
        solver = z3bridge._new_solver(self.ctx, budget)
        return z3bridge._Prepared(self.ctx, solver, z3bridge._new_parser(self.ctx), budget,
                                  shared=True)

    def release(self, used) -> None:
        from dl.arith import z3bridge
        z3bridge._discard(used)


def run(path_name: str, obligations: list[Obligation]) -> tuple[dict, float]:
    from dl.arith import z3bridge
    order = obligations[::-1] if path_name.endswith("-rev") else obligations
    source = SharedContext() if path_name.startswith("shared") else None
    start = time.process_time()
    out = {}
    for ob in order:
        out[ob.name] = ask_reference(ob) if path_name == "reference" else ask_bridge(ob, source)
    return out, time.process_time() - start


def agree(a: tuple, b: tuple) -> bool:
    if a == b:
        return True
    # the reference leaves an irrational model to the bridge's rules (checked next to it)
    return a[0] == "sat, irrational" and b[0] in ("invalid", "unknown") and a[2] == b[2] \
        or b[0] == "sat, irrational" and a[0] in ("invalid", "unknown") and a[2] == b[2]


def compare(name_a: str, a: dict, name_b: str, b: dict) -> int:
    kinds: dict[str, list[str]] = {"verdict": [], "counterexample": [], "work": []}
    for k in a:
        x, y = a[k], b[k]
        if agree(x, y):
            continue
        vx, vy = x[0].split(",")[0], y[0].split(",")[0]
        if vx != vy and {vx, vy} != {"sat", "invalid"} and {vx, vy} != {"sat", "unknown"}:
            kind = "verdict"
        elif x[1] != y[1] and x[0] == y[0] == "invalid":
            kind = "counterexample"
        else:
            kind = "work"
        kinds[kind].append(f"    {kind}: {k}: {name_a} {x[0]} {x[2]:,} steps {dict(x[1])}  |  "
                           f"{name_b} {y[0]} {y[2]:,} steps {dict(y[1])}")
    verdicts, cex, work = (len(kinds[k]) for k in ("verdict", "counterexample", "work"))
    # every differing verdict, then a few of the others
    first = kinds["verdict"] + kinds["counterexample"][:3] + kinds["work"][:3]
    differ = sum(1 for k in a if not agree(a[k], b[k]))
    print(f"  {name_a:10s} vs {name_b:10s}: {len(a) - differ:5d} of {len(a)} agree; "
          f"verdicts differ {verdicts}, counterexamples differ {cex}, only the amount of z3 "
          f"work differs {work}")
    for line in first:
        print(line)
    return differ


def _only_unrepeatable_work(obligations: list[Obligation], results: dict) -> bool:
    """Where fresh contexts differ from the reference only in z3's amount of work, is that
    because z3 itself does not repeat it?  z3's strategy for nonlinear real arithmetic is a
    portfolio of sub-strategies each given a *wall-clock* slice (``try_for(..., 4000)`` and
    more in ``src/tactic/smtlogics/qfnra_tactic.cpp``), so a question that runs for seconds
    does a load-dependent amount of work even in one process with the plain API."""
    by_name = {ob.name: ob for ob in obligations}
    suspects = sorted({k for n in ("fresh", "fresh-rev") if n in results
                       for k, v in results[n].items() if not agree(results["reference"][k], v)})
    ok = True
    for k in suspects:
        ref = results["reference"][k]
        others = [results[n][k] for n in ("fresh", "fresh-rev") if n in results]
        if any(o[:2] != ref[:2] for o in others):
            ok = False                 # a verdict or a counterexample: never excused
            continue
        again = [ask_reference(by_name[k])[2] for _ in range(2)]
        repeatable = len({ref[2], *again}) == 1
        print(f"  {k}: reference work {ref[2]:,}, again {again[0]:,} and {again[1]:,}: "
              + ("z3 repeats itself, the bridge does not: a real difference" if repeatable
                 else "z3 itself does not repeat this amount of work (wall-clock slices)"))
        ok = ok and not repeatable
    return ok


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dump", type=Path, default=DEFAULT_DUMP)
    ap.add_argument("--make-dump", action="store_true")
    ap.add_argument("--limit", type=int, default=None, help="only the first N obligations")
    ap.add_argument("--paths", nargs="*",
                    default=["reference", "fresh", "fresh-rev", "shared", "shared-rev"])
    args = ap.parse_args(argv)
    if args.make_dump or not any(args.dump.glob("*.smt2")):
        make_dump(args.dump)
    files = sorted(args.dump.glob("*.smt2"))[:args.limit]
    obligations = [Obligation(p) for p in files]
    print(f"# bench/oracle_independence.py at {time.strftime('%Y-%m-%d %H:%M')}: "
          f"{len(obligations)} obligations from {args.dump} ({load()})", flush=True)
    results = {}
    for name in args.paths:
        results[name], secs = run(name, obligations)
        counts: dict[str, int] = {}
        for r in results[name].values():
            counts[r[0]] = counts.get(r[0], 0) + 1
        print(f"  {name:10s} {secs:7.2f} s CPU  {dict(sorted(counts.items()))}  ({load()})",
              flush=True)
    names = list(results)
    differ = {}
    for other in names[1:]:
        base = "reference" if "reference" in results else names[0]
        if other != base:
            differ[other] = compare(base, results[base], other, results[other])
    if "shared" in results and "shared-rev" in results:
        differ["shared order"] = compare("shared", results["shared"], "shared-rev",
                                         results["shared-rev"])
    fresh_ok = all(differ.get(n, 0) == 0 for n in ("fresh", "fresh-rev"))
    if not fresh_ok and "reference" in results:
        fresh_ok = _only_unrepeatable_work(obligations, results)
    print("fresh contexts: " + ("the same answers everywhere" if fresh_ok else "DIFFER"))
    if any(n in differ for n in ("shared", "shared-rev")):
        same = all(differ.get(n, 0) == 0 for n in ("shared", "shared-rev", "shared order"))
        print("shared context: " + ("the same answers on this corpus (not a proof: see "
                                    "SharedContext)" if same else
                                    "answers DIFFER from fresh contexts: stays off"))
    return 0 if fresh_ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
