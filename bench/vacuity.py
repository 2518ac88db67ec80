"""What the vacuity checks cost (issue 22): `dl verify --all` with the default effort
(`--vacuity quick`) against `--vacuity off`, cold (`--no-cache`) and warm (the proof cache
filled by a first run), in fresh processes.  The figure is the CPU time (user + system) of the
child process — on a shared machine its wall time mostly measures the neighbours — and, for
reference, its wall time; each is the median of R runs, alternating the two efforts so that a
change of load hits both.  It also prints the checks' own time per model (the JSON report's
``vacuity.seconds``).

    .venv/bin/python bench/vacuity.py [--repeat R] [--cold-only | --warm-only]

The goal: quick costs at most 1.5x off.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run(effort: str, cache: str | None, json_out: str | None = None) -> tuple[float, float]:
    """(CPU seconds, wall seconds) of one `dl verify --all` process."""
    args = [sys.executable, str(ROOT / "cli.py"), "verify", "--all", "-q",
            "--vacuity", effort] + (["--cache", cache] if cache else ["--no-cache"]) + \
        (["--json", json_out] if json_out else [])
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    # the cache (and its key) in a folder of the benchmark's own, never the user's
    proc = subprocess.run(args, capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT),
                               "XDG_CACHE_HOME": cache or tempfile.gettempdir()})
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.exit(f"dl verify --all --vacuity {effort} exited {proc.returncode}:\n"
                 f"{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall


def compare(label: str, cache: str | None, repeat: int) -> None:
    times = {"off": [], "quick": []}
    for _ in range(repeat):
        for effort in ("off", "quick"):
            times[effort].append(run(effort, cache))
    off_cpu = statistics.median(c for c, _ in times["off"])
    on_cpu = statistics.median(c for c, _ in times["quick"])
    off_wall = statistics.median(w for _, w in times["off"])
    on_wall = statistics.median(w for _, w in times["quick"])
    print(f"{label:6}  off {off_cpu:7.2f} s CPU ({off_wall:6.2f} s wall)   "
          f"quick {on_cpu:7.2f} s CPU ({on_wall:6.2f} s wall)   "
          f"ratio {on_cpu / off_cpu:5.2f} CPU, {on_wall / off_wall:5.2f} wall   "
          f"(median of {repeat})")


def per_model(cache: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "r.json")
        run("quick", cache, out)
        doc = json.loads(Path(out).read_text())
    print("\nthe checks' own time per entry (quick):")
    for f in doc["files"]:
        for e in f["entries"]:
            v = e.get("vacuity") or {}
            found = sorted({c["status"] for c in v.get("checks", [])})
            print(f"  {f['file']:44} #{e['index']}  proof {e['seconds']:6.3f} s  "
                  f"checks {v.get('seconds', 0):6.3f} s  {', '.join(found)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cold-only", action="store_true")
    ap.add_argument("--warm-only", action="store_true")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        if not a.warm_only:
            compare("cold", None, a.repeat)
        if not a.cold_only:
            run("off", cache)                 # fill the cache
            compare("warm", cache, a.repeat)
            per_model(cache)


if __name__ == "__main__":
    main()
