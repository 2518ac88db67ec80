"""Speed figures of issue 14, each measured in one run and printed as a ratio (never asserted).

    .venv/bin/python bench/speed.py            # every figure
    .venv/bin/python bench/speed.py loop ode   # only some (names below)

Figures (CPU seconds, of this process or of the child; absolute times are noisy on a shared
machine, the ratios are what counts, and the load average is printed with each):

  intermediate  in-process ``verify intermediate`` (proof script, no cache): total time and the
                sum of z3's own ``check`` time; goal ratio <= 1.3
  auto          ``auto`` on the intermediate model from its annotations alone (no proof
                script; it ends open): z3's share of the time; goal >= 50%
  startup       ``dl --help`` and ``dl verify`` of a one-entry trivial file, against
                ``python -c "import z3"``; and whether sympy was imported; goal <= 1.3x
  warm          ``dl verify --all`` cold and warm (proof cache): goal warm <= 0.15x cold
  loop          a loop whose body is n assignments ``x:=x+1`` (invariant = postcondition
                ``x>0``), n = 400 and 800: goal t(800)/t(400) <= 2.2, z3 >= 30% at 800
  ode           an ODE with k variables (a chain x1'=1, x2'=x1, ...) and a chain of k
                differential cuts, k = 20 and 40: the same goals
  memory        peak resident memory of ``dl verify --all`` and of the largest archive
  phases        where the oracle's time goes, per phase of a question (CPU of the thread that
                runs it), for ``intermediate`` with its script and for ``auto`` on it: what
                is not z3's ``check`` is ours (or z3's set-up around it)

The numbers before and after the oracle work are in ``bench/speed.md``.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

PY = sys.executable


def cpu() -> float:
    """CPU seconds of this process (all threads): on a machine shared with other jobs, wall
    time measures the neighbours as much as us."""
    return time.process_time()


def load() -> str:
    return f"load {os.getloadavg()[0]:.1f}"


class Z3Clock:
    """Sums the CPU time spent inside ``z3.Solver.check`` (z3's own solving time), measured
    on the calling thread, which is where z3 solves."""

    def __init__(self):
        import z3
        self.z3 = z3
        self.seconds = 0.0
        self.calls = 0

    def __enter__(self):
        original = self.original = self.z3.Solver.check
        clock = self

        def check(solver, *args):
            start = time.thread_time()
            try:
                return original(solver, *args)
            finally:
                clock.seconds += time.thread_time() - start
                clock.calls += 1

        self.z3.Solver.check = check
        return self

    def __exit__(self, *exc):
        self.z3.Solver.check = self.original


def _no_cache():
    from dl.arith import z3bridge
    z3bridge.configure(cache=None, dump_dir=None)


#: CPU seconds of the main thread in the last timed_verify (without the helper thread that
#: makes the next z3 context while z3 solves: that work runs on the other core)
LAST_MAIN_THREAD = [0.0]


def timed_verify(path: Path, with_script: bool = True) -> tuple[float, float, int, list[str]]:
    """(total CPU seconds, z3 check seconds, z3 calls, statuses) of one in-process verify_file."""
    from dl.verify import load_proof_module, resolve_target, verify_file
    _no_cache()
    model, proof = resolve_target(str(path))
    module = load_proof_module(proof) if (with_script and proof is not None) else None
    with Z3Clock() as clock:
        start, main = cpu(), time.thread_time()
        result = verify_file(model, proof_module=module)
        total, LAST_MAIN_THREAD[0] = cpu() - start, time.thread_time() - main
    return total, clock.seconds, clock.calls, [e.status for e in result.entries] or [result.error]


def _main_thread(z3s: float, total: float) -> str:
    """The main thread's share, and the rest: the helper thread, which makes each question's
    fresh z3 context ahead of time and deletes the used ones (z3's cost of a context of its
    own per question: see bench/oracle_independence.py for why contexts are not shared)."""
    t = LAST_MAIN_THREAD[0]
    return (f"main thread {t:5.2f} s ({t / z3s:4.2f}x z3, {100 * z3s / t:4.1f}% z3), "
            f"helper thread (fresh contexts) {total - t:5.2f} s")


REPEAT = 3      # in-process figures: the run with the least CPU time of this many


def _best(runs):
    """The run with the least total CPU time (the least disturbed by the neighbours)."""
    return min(runs, key=lambda r: r[0])


def fig_intermediate() -> None:
    best = _best([(*timed_verify(ROOT / "models" / "intermediate.kyx"), LAST_MAIN_THREAD[0])
                  for _ in range(REPEAT)])
    (total, z3s, n, st), LAST_MAIN_THREAD[0] = best[:4], best[4]
    print(f"intermediate (script): {total:7.2f} s total, z3 check {z3s:6.2f} s in {n} calls, "
          f"ratio {total / z3s:5.2f}x; {_main_thread(z3s, total)}  [{', '.join(st)}]  "
          f"(goal <= 1.3x; {load()})")


def fig_auto() -> None:
    runs = [(*timed_verify(ROOT / "models" / "intermediate.kyx", with_script=False),
             LAST_MAIN_THREAD[0]) for _ in range(REPEAT)]
    # the first run is what a `dl verify` process pays (it imports what auto needs on first
    # use, e.g. sympy); the best is the steady state
    first = runs[0]
    print(f"intermediate (auto), first run in this process: {first[0]:7.2f} s total, z3 check "
          f"{first[1]:6.2f} s, z3 share {100 * first[1] / first[0]:5.1f}%")
    best = _best(runs)
    (total, z3s, n, st), LAST_MAIN_THREAD[0] = best[:4], best[4]
    print(f"intermediate (auto):   {total:7.2f} s total, z3 check {z3s:6.2f} s in {n} calls, "
          f"z3 share {100 * z3s / total:5.1f}%; {_main_thread(z3s, total)}  [{', '.join(st)}]  "
          f"(goal >= 50%; {load()})")


def _child_cpu(cmd: list[str], **kw) -> tuple[float, float]:
    """(CPU seconds, peak resident MB) of one child process (user + system time)."""
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, **kw)
    _, _, usage = os.wait4(proc.pid, 0)
    return usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024


def _wall(cmd: list[str], repeat: int = 5, **kw) -> float:
    """The least CPU time of ``repeat`` runs of a child process (the name is historical)."""
    return min(_child_cpu(cmd, **kw)[0] for _ in range(repeat))


TRIVIAL = """ArchiveEntry "trivial"
ProgramVariables Real x; End.
Problem x >= 0 -> x + 1 > 0 End.
End.
"""


def fig_startup() -> None:
    """``dl --help`` and ``dl verify`` of a trivial file against ``import z3`` (child CPU, best
    of 5).  Where the environment sets ``PYTHONDONTWRITEBYTECODE`` (this machine's does, and
    the worktrees have no ``__pycache__``), every start compiles all of ``dl`` from source
    while z3 comes precompiled from pip; the figure is then also given with bytecode caches
    (the variable unset for the child, after one run that writes them), as an installed
    ``dl`` runs."""
    bare = _wall([PY, "-c", "pass"])
    base = _wall([PY, "-c", "import z3"])
    helpt = _wall([PY, str(ROOT / "cli.py"), "--help"])
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "trivial.kyx"
        f.write_text(TRIVIAL)
        cmd = [PY, str(ROOT / "cli.py"), "verify", "-q", "--no-cache", str(f)]
        compiled = os.environ.get("PYTHONDONTWRITEBYTECODE") and \
            not (ROOT / "dl" / "__pycache__").is_dir()
        verify = _wall(cmd)
        cached = None
        if compiled:
            env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
            _child_cpu(cmd, env=env)                     # writes the __pycache__ folders
            cached = (_wall([PY, "-c", "import z3"], env=env), _wall(cmd, env=env))
        probe = ("import sys, cli\n"
                 "sys.argv = ['dl', 'verify', '-q', '--no-cache', sys.argv[1]]\n"
                 "try:\n    cli.main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
                 "print('SYMPY' if 'sympy' in sys.modules else 'NOSYMPY')")
        out = subprocess.run([PY, "-c", probe, str(f)], capture_output=True, text=True,
                             cwd=ROOT).stdout
    sympy = "imports sympy" if "SYMPY" in out.replace("NOSYMPY", "") else "no sympy"
    print(f"startup: python alone {bare:5.2f} s; import z3 {base:5.2f} s; dl --help {helpt:5.2f} s "
          f"({helpt / base:4.2f}x); dl verify trivial {verify:5.2f} s ({verify / base:4.2f}x), "
          f"{sympy}{', dl compiled from source (no __pycache__)' if compiled else ''}  "
          f"(goal <= 1.3x; {load()})")
    if cached:
        print(f"startup with bytecode caches (written once, as an installed dl has): import z3 "
              f"{cached[0]:5.2f} s; dl verify trivial {cached[1]:5.2f} s "
              f"({cached[1] / cached[0]:4.2f}x)  ({load()})")


def _run_rss(cmd: list[str], **kw) -> tuple[float, float]:
    """(CPU seconds, peak resident MB) of one child process."""
    return _child_cpu(cmd, **kw)


# counts the kernel rule applications of a run (every Provable.apply goes through _run_rule)
_RULE_PROBE = """\
import atexit, collections, json, runpy, sys
out = sys.argv.pop(1)
import dl.kernel.proof as kp
counts = collections.Counter()
run = kp._run_rule

def counted(rule, goal, args):
    counts[rule] += 1
    return run(rule, goal, args)

kp._run_rule = counted
atexit.register(lambda: open(out, "w").write(json.dumps(counts)))
sys.argv = sys.argv[1:]
runpy.run_path(sys.argv[0], run_name="__main__")
"""


def _rule_counts(args: list[str]) -> dict[str, int]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "rules"
        _child_cpu([PY, "-c", _RULE_PROBE, str(out), str(ROOT / "cli.py"), *args])
        return json.loads(out.read_text()) if out.exists() else {}


def fig_warm() -> None:
    compiled = os.environ.get("PYTHONDONTWRITEBYTECODE") and \
        not (ROOT / "dl" / "__pycache__").is_dir()
    with tempfile.TemporaryDirectory() as tmp:
        args = ["verify", "-q", "--all", "--cache", str(Path(tmp) / "c")]
        cmd = [PY, str(ROOT / "cli.py"), *args]
        cold, rss = _run_rss(cmd)
        warm, _ = _run_rss(cmd)
        counts = _rule_counts(args)          # a third, warm run, counted (not timed)
    top = ", ".join(f"{r} {n}" for r, n in sorted(counts.items(), key=lambda kv: -kv[1])[:4])
    print(f"verify --all: cold {cold:6.2f} s, warm {warm:6.2f} s, ratio {warm / cold:4.2f}  "
          f"(goal <= 0.15){', dl compiled from source (no __pycache__)' if compiled else ''}; "
          f"peak memory cold {rss:6.1f} MB  ({load()})")
    print(f"verify --all, warm: {sum(counts.values())} kernel rule applications ({top})  "
          f"({load()})")
    if compiled:
        # as an installed dl runs (see fig_startup): compiling dl from source is the same
        # 0.1-0.2 s in both runs, a larger share of the warm one
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        subprocess.run([PY, "-m", "compileall", "-q", str(ROOT / "dl"), str(ROOT / "proofs"),
                        str(ROOT / "cli.py")], env=env, check=True, stdout=subprocess.DEVNULL)
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [PY, str(ROOT / "cli.py"), "verify", "-q", "--all", "--cache",
                   str(Path(tmp) / "c")]
            cold, _ = _run_rss(cmd, env=env)
            warm, _ = _run_rss(cmd, env=env)
        print(f"verify --all with bytecode caches: cold {cold:6.2f} s, warm {warm:6.2f} s, "
              f"ratio {warm / cold:4.2f}  (goal <= 0.15; {load()})")


def loop_formula(n: int):
    from dl.syntax import Box, Cmp, Compose, Imply, Loop, Number, Plus, Var, Assign
    x = Var("x")
    body = Assign("x", Plus(x, Number(1)))
    for _ in range(n - 1):
        body = Compose(Assign("x", Plus(x, Number(1))), body)
    post = Cmp(">", x, Number(0))
    return Imply(post, Box(Loop(body, (post,)), post))


def ode_formula(k: int):
    from dl.syntax import ODE, Box, Cmp, Imply, Number, Var, conj
    names = [f"x{i}" for i in range(1, k + 1)]
    eqs = [(names[0], Number(1))] + [(names[i], Var(names[i - 1])) for i in range(1, k)]
    facts = [Cmp(">=", Var(x), Number(0)) for x in names]
    return Imply(conj(facts), Box(ODE(tuple(eqs), invariants=tuple(facts)), facts[-1]))


def timed_auto(formula) -> tuple[float, float, bool, int]:
    """(CPU seconds, z3 check seconds, proved, z3 questions) of ``auto`` on ``formula``."""
    from dl.tactics.auto import auto
    from dl.tactics.core import ProofSession
    _no_cache()
    with Z3Clock() as clock:
        start = cpu()
        s = ProofSession(formula)
        auto(s)
        total = cpu() - start
    return total, clock.seconds, s.proved, clock.calls


def _growth(name: str, build, sizes) -> None:
    rows = []
    for n in sizes:
        total, z3s, proved, calls = _best([timed_auto(build(n)) for _ in range(REPEAT)])
        rows.append((n, total, z3s, proved))
        print(f"{name} n={n:4d}: {total:7.2f} s, z3 {100 * z3s / total:5.1f}% in {calls} "
              f"questions, {'proved' if proved else 'NOT proved'}  ({load()})")
    (n1, t1, z1, _), (n2, t2, z2, _) = rows[-2], rows[-1]
    print(f"{name}: t({n2})/t({n1}) = {t2 / t1:4.2f} (goal <= 2.2), z3 at n={n2}: "
          f"{100 * z2 / t2:4.1f}% (goal >= 30%); of which ours (all but z3's check) "
          f"{(t2 - z2) / (t1 - z1):4.2f}, z3's check {z2 / z1:4.2f}")


def fig_loop() -> None:
    _growth("loop", loop_formula, (400, 800))


def fig_ode() -> None:
    _growth("ode ", ode_formula, (20, 40))


def largest_archive() -> Path:
    files = list((ROOT / "tests" / "corpus").rglob("*.kyx")) + list((ROOT / "models").rglob("*.kyx"))
    return max(files, key=lambda p: p.stat().st_size)


_PEAK_PROBE = """\
import atexit, runpy, sys
out = sys.argv.pop(1)

def peak():
    # VmHWM: this process's own peak resident set (the rusage of a child would start from
    # the parent's size at fork, since Linux keeps the high-water mark across exec)
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            open(out, "w").write(line.split()[1])

atexit.register(peak)
sys.argv = sys.argv[1:]
runpy.run_path(sys.argv[0], run_name="__main__")
"""


def _peak_mb(args: list[str]) -> tuple[float, float]:
    """(CPU seconds, peak resident MB) of ``cli.py args`` in a child process."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "peak"
        secs, _ = _child_cpu([PY, "-c", _PEAK_PROBE, str(out), str(ROOT / "cli.py"), *args])
        kb = float(out.read_text()) if out.exists() else float("nan")
    return secs, kb / 1024


def fig_memory() -> None:
    big = largest_archive()
    secs, rss = _peak_mb(["verify", "-q", "--no-cache", str(big)])
    secs2, rss2 = _peak_mb(["verify", "-q", "--no-cache", "--all"])
    print(f"memory: peak {rss2:6.1f} MB for verify --all ({secs2:5.1f} s), "
          f"{rss:6.1f} MB for the largest archive {big.relative_to(ROOT)} ({secs:5.1f} s)  ({load()})")


#: the phases of a question: (label, object path in the bridge, which thread runs it).  A
#: name the bridge does not have is skipped, so the figure also runs on older bridges.
PHASES = [
    ("decide, all of it", "decide", "main"),
    ("SMT-LIB printing (_Query)", "_Query", "main"),
    ("waiting for the helper (take)", "_solvers.take", "main"),
    ("z3 parse (parse_smt2_string)", "z3.parse_smt2_string", "main"),
    ("z3 parse (parser context)", "_parse", "main"),
    ("solver parameters (Solver.set)", "z3.Solver.set", "either"),
    ("assert (Solver.add)", "z3.Solver.add", "main"),
    ("z3 check", "z3.Solver.check", "main"),
    ("resource count (_resources)", "_resources", "main"),
    ("model reading + exact re-check", "_checked_counterexample", "main"),
    ("  of which exact evaluation", "eval_formula", "main"),
    ("fresh context + solver (helper)", "_fresh_solver", "helper"),
    ("deleting used contexts", "_discard", "either"),
]


def _resolve(path: str):
    import z3
    from dl.arith import z3bridge
    parts = path.split(".")
    obj = z3 if parts[0] == "z3" else z3bridge
    for name in parts[1:-1] if parts[0] == "z3" else parts[:-1]:
        obj = getattr(obj, name)
    return (obj, parts[-1]) if hasattr(obj, parts[-1]) else None


def _profile_phases(with_script: bool) -> None:
    import collections
    import threading
    acc: dict = collections.defaultdict(float)
    calls: collections.Counter = collections.Counter()
    undo = []
    for label, path, _ in PHASES:
        where = _resolve(path)
        if where is None:
            continue
        obj, name = where
        original = getattr(obj, name)

        def timed(*a, _f=original, _label=label, **k):
            start = time.thread_time()
            try:
                return _f(*a, **k)
            finally:
                key = (_label, threading.current_thread() is threading.main_thread())
                acc[key] += time.thread_time() - start
                calls[key] += 1
        setattr(obj, name, timed)
        undo.append((obj, name, original))
    try:
        for _ in range(2):          # the second run: imports and first-use costs paid
            acc.clear()
            calls.clear()
            total, _, n, st = timed_verify(ROOT / "models" / "intermediate.kyx", with_script)
    finally:
        for obj, name, original in reversed(undo):
            setattr(obj, name, original)
    main = LAST_MAIN_THREAD[0]
    what = "intermediate (script)" if with_script else "intermediate (auto)"
    print(f"phases of {what}: {total:6.3f} s CPU in all, main thread {main:6.3f} s, "
          f"{n} questions [{', '.join(st)}]  ({load()})")
    inside = acc.get(("decide, all of it", True), 0.0)
    for label, _, _ in PHASES:
        for on_main in (True, False):
            if (label, on_main) in acc:
                s = acc[(label, on_main)]
                print(f"  {label:34s} {'main  ' if on_main else 'helper'} {1000 * s:8.1f} ms "
                      f"in {calls[(label, on_main)]:3d} calls, {1000 * s / calls[(label, on_main)]:6.2f} ms "
                      f"per call")
    named = sum(v for (label, on_main), v in acc.items()
                if on_main and label != "decide, all of it" and not label.startswith(" "))
    print(f"  {'rest of decide (e.g. deleting the':34s} main   {1000 * (inside - named):8.1f} ms"
          f"\n  {'  used context on the main thread)':34s}")
    print(f"  {'outside decide (kernel, tactics)':34s} main   {1000 * (main - inside):8.1f} ms")


def fig_phases() -> None:
    _profile_phases(True)
    _profile_phases(False)


FIGURES = {"intermediate": fig_intermediate, "auto": fig_auto, "startup": fig_startup,
           "warm": fig_warm, "loop": fig_loop, "ode": fig_ode, "memory": fig_memory,
           "phases": fig_phases}


def main(argv: list[str]) -> None:
    names = argv or list(FIGURES)
    for n in names:
        if n not in FIGURES:
            sys.exit(f"unknown figure {n!r}; choose from {', '.join(FIGURES)}")
    print(f"# bench/speed.py at {time.strftime('%Y-%m-%d %H:%M')}, load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for n in names:
        FIGURES[n]()
        sys.stdout.flush()


if __name__ == "__main__":
    main(sys.argv[1:])
