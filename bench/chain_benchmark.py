"""Benchmark of the chain proof (issue 13): for N = 1, 2, 4, 8, 16, 32 followers, the number of
obligations, the wall time, the z3 time, the time outside z3 (kernel and tactics), the kernel
steps, the largest obligation (robots and atoms it mentions), and the ratio of consecutive
wall times (linear growth doubles the time with N).  The load average is printed with every
row: the machine is shared, so read the ratios next to it.

    .venv/bin/python bench/chain_benchmark.py [--sizes 1,2,4,8,16,32] [--profile N [--profile-out F]]
    .venv/bin/python bench/chain_benchmark.py --follower 2d --sizes 1,2,4,8

``--follower 2d`` measures the chain of differential-drive followers (dl/chain/model2d.py,
proofs/chain2d.py) instead of the section-5 chain.

No proof cache (every obligation goes to z3).  Timings are printed, never asserted.
"""
from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import re
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from dl.arith import z3bridge  # noqa: E402
from dl.chain.command import paused_gc  # noqa: E402
from dl.chain.command import FOLLOWERS, chain_of  # noqa: E402
from dl.parse import parse_archive  # noqa: E402
from dl.verify import verify_entry  # noqa: E402


def atoms(text: str) -> int:
    """Comparisons in an obligation: a measure of its size."""
    return len(re.findall(r"<=|>=|!=|<|>|=", text.replace("<->", " ").replace("->", " ")))


class Z3Clock:
    """CPU seconds spent inside the oracle: on a shared machine, CPU time is what this process
    did; wall time also counts the other engineers' work."""
    cpu = 0.0

    @classmethod
    def install(cls) -> None:
        decide = z3bridge.decide

        def timed(*args, **kwargs):
            start = time.process_time()
            try:
                return decide(*args, **kwargs)
            finally:
                cls.cpu += time.process_time() - start
        z3bridge.decide = timed


_ROBOT_NAME = re.compile(r"\b(?:(?:fvx|fvy|fx|fy|fv|fdx|fdy|w|ahx|ahy|hx|hy|hvx|hvy)([0-9]+)"
                         r"|(lx|ly|lv|ldx|ldy|la|r))\b")


def robots_in_text(text: str) -> int:
    """How many robots an obligation's text names (a regular expression over the names, so
    that the column costs nothing next to the proof; the tests use the parser)."""
    return len({m.group(1) or "0" for m in _ROBOT_NAME.finditer(text)})


def measure(n: int, follower: str = "intermediate"):
    chain_text, prove, _, _ = chain_of(follower)
    entry = parse_archive(chain_text(n), f"<chain {n}>").entries[0]
    load = os.getloadavg()[0]
    Z3Clock.cpu = 0.0
    start, cpu_start = time.perf_counter(), time.process_time()
    with paused_gc():                    # as `dl chain N` runs it
        result = verify_entry(entry, prove, "chain")
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    z3s = result.z3_seconds
    steps = len(result.session.provable.steps)
    widest = max((robots_in_text(o.formula) for o in result.obligations), default=0)
    biggest = max((atoms(o.formula) for o in result.obligations), default=0)
    return result, wall, cpu, z3s, Z3Clock.cpu, steps, widest, biggest, load


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="1,2,4,8,16,32")
    p.add_argument("--repeat", type=int, default=1, metavar="R",
                   help="prove each size R times and keep the run with the least CPU time "
                        "(the machine is shared: the minimum is the least disturbed run)")
    p.add_argument("--follower", choices=FOLLOWERS, default="intermediate",
                   help="the chain's followers (as `dl chain --follower`)")
    p.add_argument("--profile", type=int, metavar="N",
                   help="profile the proof of N followers and print the top functions "
                        "(by cumulative and by own time)")
    p.add_argument("--profile-out", metavar="FILE", help="also write the profile (pstats)")
    args = p.parse_args(argv)
    z3bridge.configure(cache=None, dump_dir=None)
    Z3Clock.install()
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        measure(args.profile, args.follower)
        prof.disable()
        print(f"profile of N = {args.profile}, load {os.getloadavg()[0]:.1f}")
        stats = pstats.Stats(prof)
        if args.profile_out:
            stats.dump_stats(args.profile_out)
        stats.sort_stats("cumulative").print_stats(35)
        stats.sort_stats("tottime").print_stats(35)
        return 0
    sizes = [int(s) for s in args.sizes.split(",")]
    print(f"{'N':>3} {'status':7} {'oblig.':>6} {'wall s':>7} {'cpu s':>7} {'z3 wall':>7} "
          f"{'z3 cpu':>7} {'rest cpu':>8} {'steps':>6} {'robots':>6} {'atoms':>5} "
          f"{'wall x':>6} {'cpu x':>6} {'z3cpu x':>7} {'z3 ms/q':>7} {'load':>5}")
    prev = None
    for n in sizes:
        runs = [measure(n, args.follower) for _ in range(max(args.repeat, 1))]
        result, wall, cpu, z3s, z3cpu, steps, widest, biggest, load = min(runs,
                                                                           key=lambda r: r[2])
        ratios = (f"{wall / prev[0]:6.2f} {cpu / prev[1]:6.2f} {z3cpu / prev[2]:7.2f}" if prev
                  else f"{'':6} {'':6} {'':7}")
        print(f"{n:3} {result.status:7} {len(result.obligations):6} {wall:7.2f} {cpu:7.2f} "
              f"{z3s:7.2f} {z3cpu:7.2f} {cpu - z3cpu:8.2f} {steps:6} {widest:6} {biggest:5} "
              f"{ratios} {1000 * z3cpu / max(len(result.obligations), 1):7.1f} {load:5.1f}",
              flush=True)
        prev = (wall, cpu, z3cpu)
    print("wall x, cpu x, z3cpu x: ratio to the previous row; robots: the most robots one "
          "obligation mentions (2 = one link); atoms: the most comparisons in one obligation; "
          "z3 ms/q: z3 CPU per obligation; "
          f"load: 1-minute load average when the row started ({os.cpu_count()} cores)"
          + (f"; each row the least-CPU of {args.repeat} runs" if args.repeat > 1 else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
