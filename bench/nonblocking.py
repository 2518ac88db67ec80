"""Non-blocking proofs (dl.vacuity.nonblocking) over our models and the chain: status and time.

    PYTHONPATH=. .venv/bin/python bench/nonblocking.py [MODEL...] [--chain N...] [--timeout S]

Without arguments: every model in models/ and the chain for N = 1, 2, 5.  One line per
entry: its status, the form of the formula proved (direct ``J -> [ctrl]<plant&Q>t>=T`` or
environment ``J -> [ctrl](<env&Qe>t>=T -> <plant&Q>t>=T)``), its wall-clock time, and for "not
shown" the start of the reason.  Timings are printed, never asserted.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from dl.chain.model import chain_text  # noqa: E402
from dl.parse import parse_archive  # noqa: E402
from dl.vacuity.nonblocking import PROVED, nonblocking  # noqa: E402


def run(label: str, text: str, timeout: float) -> None:
    for e in parse_archive(text, filename=label).entries:
        start = time.perf_counter()
        r = nonblocking(e.expanded_problem(), timeout)
        seconds = time.perf_counter() - start
        form = ("environment" if "(<{" in r.detail else "direct") if r.status == PROVED else ""
        why = "" if r.status == PROVED else r.detail[:160]
        print(f"{label:40} #{e.index}  {r.status:9} {form:11} {seconds:7.2f}s  {why}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="*")
    ap.add_argument("--chain", type=int, nargs="*", default=None)
    ap.add_argument("--timeout", type=float, default=10.0)
    args = ap.parse_args()
    models = args.models or sorted(p.stem for p in (ROOT / "models").glob("*.kyx"))
    chains = args.chain if args.chain is not None else ([] if args.models else [1, 2, 5])
    for m in models:
        path = Path(m) if m.endswith(".kyx") else ROOT / "models" / f"{m}.kyx"
        run(path.stem, path.read_text(encoding="utf-8"), args.timeout)
    for n in chains:
        run(f"chain {n}", chain_text(n), args.timeout)


if __name__ == "__main__":
    main()
