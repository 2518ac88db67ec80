"""What containment costs (issue 21): ``dl verify --all``'s run phase with every entry in a
forked child (``dl.gate.run``, what the command line does) against the same entries proved
one after the other in this process (what it did before), warm proof cache; and the fork and
pipe alone (children that do nothing).  CPU seconds of this process and its children; the
machine's load average is printed too (absolute times on a shared machine are noisy).

    .venv/bin/python bench/containment.py [REPEAT]

Measured (2 cores shared by eight sessions, load 6-15, 16 entries): in-process 1.2-1.3 s
CPU, contained 1.6-2.1 s; 16 empty children 0.07-0.14 s.  ``time dl verify --all -q``, warm,
median of 5 interleaved runs, against main with every other branch of the day merged: 3.50 s
wall / 2.30 s CPU before, 3.90 s / 2.55 s after; ``--no-cache`` (one run each): 18.9 s CPU
before, 18.8 s after; ``--jobs 2`` warm: 2.6 s CPU before, 2.8 s after.
"""
from __future__ import annotations

import gc
import os
import resource
import sys


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main(repeat: int = 3) -> None:
    from dl import gate
    from dl.pipeline import isolate
    from dl.verify import all_models
    import dl.tactics.bellerophon  # noqa: F401  (imported by the run too: not measured)
    archives: dict = {}
    items, errors = gate.plan(all_models(), archives)
    cache = gate.default_cache_dir()
    gate.run(items, errors, cache_dir=cache, archives=archives)          # fill the cache
    for _ in range(repeat):
        start = _cpu()
        gate._configure_oracle(cache, None, False)
        saved = gc.get_threshold()
        gc.set_threshold(*gate._RUN_GC_THRESHOLD)
        for item in items:
            gate._run_item(item, 10.0, None, True, None, archives.get(item.model))
        gc.set_threshold(*saved)
        inproc = _cpu() - start
        start = _cpu()
        gate.run(items, errors, cache_dir=cache, archives=archives)
        contained = _cpu() - start
        start = _cpu()
        isolate.run_contained([(i, i) for i in range(len(items))], lambda task: {}, 1, 100.0)
        empty = _cpu() - start
        print(f"{len(items)} entries: in-process {inproc:.2f} s CPU, contained "
              f"{contained:.2f} s, {len(items)} empty children {empty:.3f} s  "
              f"(load {os.getloadavg()[0]:.1f})", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
