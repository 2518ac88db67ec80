"""Where the test suite spends its time: per file and per test, wall and CPU seconds.

Run it (it runs pytest itself, with the arguments you give, default ``-q -n 2``)::

    .venv/bin/python bench/suite_times.py                     # the default run, 2 workers
    .venv/bin/python bench/suite_times.py -m slow -n 2        # the slow campaign
    .venv/bin/python bench/suite_times.py tests/test_cli.py   # one file
    DL_SUITE_TIMES_JSON=t.json .venv/bin/python bench/suite_times.py   # also keep every figure
    .venv/bin/python bench/suite_times.py --show t.json          # print a kept run again
    .venv/bin/python bench/suite_times.py --compare before.json after.json   # per file, CPU

It is also the pytest plugin that measures (``-p bench.suite_times``): around every phase of
every test (setup, call, teardown) it reads the worker's CPU time (``time.process_time``) and
the CPU time of the subprocesses the test waited for (``getrusage(RUSAGE_CHILDREN)``), and
attaches them to the test's report; the controller sums them per file and per worker.  A
module- or session-scoped fixture is counted in the setup of the first test that uses it.

Run as a script, it also prints the CPU seconds of every process of the run (the controller,
its workers with their start-up and collection, and their subprocesses: ``getrusage`` of the
pytest it waited for), kept as ``process_cpu`` in the JSON.

Wall times on a shared machine are noisy: every figure is printed with ``os.getloadavg()``,
and CPU seconds are the figure to compare between runs.  Nothing here is a test verdict.
"""
from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
_OUT = "DL_SUITE_TIMES"          # where the controller writes its JSON summary


def _cpu() -> tuple[float, float]:
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time(), children.ru_utime + children.ru_stime


@pytest.hookimpl(hookwrapper=True)
def _measure(item):
    own, kids = _cpu()
    yield
    own2, kids2 = _cpu()
    item.user_properties.append(("cpu", own2 - own))
    item.user_properties.append(("cpu_children", kids2 - kids))


pytest_runtest_setup = _measure
pytest_runtest_call = _measure
pytest_runtest_teardown = _measure


class _Collector:
    def __init__(self):
        self.tests: dict[str, dict] = defaultdict(lambda: {"wall": 0.0, "cpu": 0.0,
                                                           "cpu_children": 0.0, "worker": "",
                                                           "outcome": "passed"})
        self.start = time.perf_counter()

    @pytest.hookimpl
    def pytest_runtest_logreport(self, report):
        rec = self.tests[report.nodeid]
        rec["wall"] += report.duration
        # user_properties accumulate over the phases: take the last pair of each phase
        props = [p for p in report.user_properties if p[0] in ("cpu", "cpu_children")]
        if props:
            last = dict(props[-2:])
            rec["cpu"] += last.get("cpu", 0.0)
            rec["cpu_children"] += last.get("cpu_children", 0.0)
        node = getattr(report, "node", None)
        rec["worker"] = getattr(getattr(node, "gateway", None), "id", "") or "main"
        if report.outcome != "passed" and rec["outcome"] == "passed":
            rec["outcome"] = report.outcome

    @pytest.hookimpl
    def pytest_sessionfinish(self, session):
        out = os.environ.get(_OUT)
        if out:
            Path(out).write_text(json.dumps({"wall": time.perf_counter() - self.start,
                                             "load": os.getloadavg(),
                                             "tests": self.tests}, indent=1))


def pytest_configure(config):
    # only the controller (or a run without xdist) collects; workers only measure
    if not hasattr(config, "workerinput"):
        config.pluginmanager.register(_Collector(), "suite_times_collector")


def summarise(doc: dict, top: int = 25) -> str:
    tests = doc["tests"]
    files: dict[str, dict] = defaultdict(lambda: {"n": 0, "wall": 0.0, "cpu": 0.0, "kids": 0.0})
    workers: dict[str, float] = defaultdict(float)
    for nodeid, rec in tests.items():
        f = files[nodeid.split("::")[0]]
        f["n"] += 1
        f["wall"] += rec["wall"]
        f["cpu"] += rec["cpu"]
        f["kids"] += rec["cpu_children"]
        workers[rec["worker"]] += rec["wall"]
    lines = [f"run: {doc['wall']:.1f} s wall, {len(tests)} tests, "
             f"load average at the end {tuple(round(x, 2) for x in doc['load'])}",
             "per worker (sum of test wall times): "
             + ", ".join(f"{w} {s:.1f} s" for w, s in sorted(workers.items())),
             "", f"{'file':48} {'tests':>5} {'wall s':>8} {'cpu s':>8} {'child cpu s':>11}"]
    for name, f in sorted(files.items(), key=lambda kv: -(kv[1]["cpu"] + kv[1]["kids"])):
        lines.append(f"{name:48} {f['n']:5d} {f['wall']:8.1f} {f['cpu']:8.1f} {f['kids']:11.1f}")
    total_cpu = sum(f["cpu"] + f["kids"] for f in files.values())
    lines += [f"{'total':48} {len(tests):5d} {sum(f['wall'] for f in files.values()):8.1f} "
              f"{sum(f['cpu'] for f in files.values()):8.1f} "
              f"{sum(f['kids'] for f in files.values()):11.1f}",
              f"CPU seconds in all (tests + their subprocesses): {total_cpu:.1f}"
              + (f"; all processes of the run, with start-up and collection: "
                 f"{doc['process_cpu']:.1f}" if "process_cpu" in doc else ""),
              "", f"the {top} tests that took the most CPU (wall s, cpu s incl. children):"]
    for nodeid, rec in sorted(tests.items(),
                              key=lambda kv: -(kv[1]["cpu"] + kv[1]["cpu_children"]))[:top]:
        lines.append(f"  {rec['wall']:7.1f} {rec['cpu'] + rec['cpu_children']:7.1f}  "
                     f"{rec['worker']:4} {nodeid}")
    failed = [n for n, r in tests.items() if r["outcome"] == "failed"]
    if failed:
        lines += ["", f"{len(failed)} FAILED:"] + [f"  {n}" for n in failed]
    return "\n".join(lines)


def _per_file(doc: dict) -> dict[str, tuple[int, float]]:
    files: dict[str, list] = defaultdict(lambda: [0, 0.0])
    for nodeid, rec in doc["tests"].items():
        f = files[nodeid.split("::")[0]]
        f[0] += 1
        f[1] += rec["cpu"] + rec["cpu_children"]
    return {k: (n, cpu) for k, (n, cpu) in files.items()}


def compare(before: dict, after: dict) -> str:
    """Per file: tests and CPU seconds (own + subprocesses) in two kept runs, biggest change
    first; then the totals and each run's load average, without which the figures mean little."""
    b, a = _per_file(before), _per_file(after)
    lines = [f"before: {len(before['tests'])} tests, load {tuple(round(x, 2) for x in before['load'])}",
             f"after:  {len(after['tests'])} tests, load {tuple(round(x, 2) for x in after['load'])}",
             "", f"{'file':48} {'tests':>11} {'cpu s before':>12} {'after':>8} {'change':>8}"]
    names = sorted(set(b) | set(a), key=lambda k: a.get(k, (0, 0.0))[1] - b.get(k, (0, 0.0))[1])
    for k in names:
        (nb, cb), (na, ca) = b.get(k, (0, 0.0)), a.get(k, (0, 0.0))
        lines.append(f"{k:48} {nb:5d}>{na:<5d} {cb:12.1f} {ca:8.1f} {ca - cb:+8.1f}")
    tb, ta = sum(c for _, c in b.values()), sum(c for _, c in a.values())
    lines.append(f"{'total':48} {len(before['tests']):5d}>{len(after['tests']):<5d} "
                 f"{tb:12.1f} {ta:8.1f} {ta - tb:+8.1f}")
    if "process_cpu" in before and "process_cpu" in after:
        pb, pa = before["process_cpu"], after["process_cpu"]
        lines.append(f"{'all processes (start-up, collection, tests)':48} {'':11} "
                     f"{pb:12.1f} {pa:8.1f} {pa - pb:+8.1f}")
    for name, doc in (("before", before), ("after", after)):
        if "wall" in doc:
            lines.append(f"{name}: {doc['wall']:.1f} s wall")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    import shutil
    import tempfile
    if argv[:1] == ["--compare"]:
        print(compare(*(json.loads(Path(p).read_text()) for p in argv[1:3])))
        return 0
    if argv[:1] == ["--show"]:
        print(summarise(json.loads(Path(argv[1]).read_text()), top=int(os.environ.get(
            "DL_SUITE_TIMES_TOP", "25"))))
        return 0
    args = argv or ["-q", "-n", "2"]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "times.json"
        env = dict(os.environ, **{_OUT: str(out)})
        print(f"load average before: {os.getloadavg()}", flush=True)
        start, kids = time.perf_counter(), _cpu()[1]
        proc = subprocess.run([sys.executable, "-m", "pytest", "-p", "bench.suite_times",
                               "-p", "no:cacheprovider", *args], cwd=ROOT, env=env)
        wall = time.perf_counter() - start
        # every process of the run: the controller, its workers (start-up, collection, tests)
        # and what they waited for; the per-test figures below leave out start-up and collection
        total = _cpu()[1] - kids
        print(f"\npytest exit status {proc.returncode}, {wall:.1f} s wall, {total:.1f} CPU s in all "
              f"processes (load average after: {os.getloadavg()})\n")
        if out.exists():
            doc = json.loads(out.read_text())
            doc["process_cpu"] = total
            out.write_text(json.dumps(doc, indent=1))
            print(summarise(doc, top=int(os.environ.get("DL_SUITE_TIMES_TOP", "25"))))
            if os.environ.get("DL_SUITE_TIMES_JSON"):
                shutil.copy(out, os.environ["DL_SUITE_TIMES_JSON"])
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
