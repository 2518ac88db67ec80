"""The ``dl explain`` pages of every model, measured: size, time to generate, time to load.

    python bench/explain_pages.py [NAME ...] [--chain N] [--no-browser] [--repeat R]

For each model of ``models/`` (or the NAMEs given), ``dl chain N`` (default 8) and one broken
model (intermediate with cut 1's ODE sign flipped, so the page has a failing step), it proves
the model once (not measured: the proof is ``dl verify``'s business), then prints

    page      the HTML page's size in MB
    generate  seconds to build and render the page from the recorded proof (best of R)
    load      milliseconds headless Chromium took from navigation start to the load event and
              the first layout (tests/pagecheck.py; needs Debian's ``chromium``)
    math      how many <math> elements the page has
    problems  what tests/pagecheck.py found: content wider than the viewport outside a
              scroll box, content cut off on the left of its scroll box, cut formulas

Targets (issue #24): every page at most 2 MB, generated in under 2 s, loaded in under 2 s.
Nothing here is asserted; tests/test_explain_browser.py checks the pages' verdicts.
"""
from __future__ import annotations

import argparse
import gc
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

BROKEN = ("intermediate", "ldy'=lv*ldx/r", "ldy'=-lv*ldx/r")


def _model(name):
    from dl.parse import parse_archive
    from dl.verify import load_proof_module, resolve_target, verify_file
    model, proof = resolve_target(name)
    module = load_proof_module(proof) if proof else None
    result = verify_file(model, None, module)
    entries = {e.name: e for e in parse_archive(model.read_text(encoding="utf-8"),
                                                str(model)).entries}
    doc = module.__doc__ if module is not None else None
    return [(r, entries.get(r.name), doc) for r in result.entries]


def _broken():
    import tempfile

    from dl.parse import parse_archive
    from dl.verify import load_proof_module, resolve_target, verify_file
    name, old, new = BROKEN
    model, proof = resolve_target(name)
    text = model.read_text(encoding="utf-8").replace(old, new)
    module = load_proof_module(proof)
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"{name}_broken.kyx"
        p.write_text(text, encoding="utf-8")
        result = verify_file(p, None, module)
    entry = parse_archive(text, str(p)).entries[0]
    return [(r, entry, module.__doc__) for r in result.entries]


def _chain(n):
    from dl.chain import proof
    from dl.chain.model import chain_text
    from dl.parse import parse_archive
    from dl.verify import verify_entry
    entry = parse_archive(chain_text(n), f"<dl chain {n}>").entries[0]
    result = verify_entry(entry, proof.prove, "proof dl/chain/proof.py", 10.0, None, index=0)
    return [(result, entry, proof.__doc__)]


def _page(parts) -> str:
    from dl.report.explain import explain
    from dl.report.explain_command import _join
    return _join([explain(r, e, "html", overview=doc) for r, e, doc in parts], "html")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("names", nargs="*")
    ap.add_argument("--chain", type=int, default=8)
    ap.add_argument("--no-browser", action="store_true")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    from pagecheck import check_page, chromium
    names = args.names or sorted(p.stem for p in (ROOT / "models").glob("*.kyx"))
    jobs = [(n, lambda n=n: _model(n)) for n in names]
    if not args.names:
        jobs += [(f"chain {args.chain}", lambda: _chain(args.chain)),
                 ("intermediate (broken)", _broken)]
    browser = None if args.no_browser else chromium()
    print(f"{'page':32} {'MB':>6} {'generate s':>10} {'load ms':>8} {'math':>6}  problems")
    if browser:     # the browser's own floor on this machine, now: a page with one formula
        tiny = "<!DOCTYPE html><html><body><p><math><mi>x</mi><mo>≤</mo><mn>1</mn></math></p></body></html>"
        floor = min(check_page(tiny)["load_ms"] for _ in range(max(1, args.repeat)))
        print(f"{'(a one-formula page)':32} {0:6.2f} {0:10.2f} {floor:8.0f} {1:>6}  -", flush=True)
    for label, prove in jobs:
        parts = prove()
        best = None
        for _ in range(max(1, args.repeat)):
            gc.collect()
            t = time.perf_counter()
            html = _page(parts)
            dt = time.perf_counter() - t
            best = dt if best is None else min(best, dt)
        mb = len(html.encode("utf-8")) / 1e6
        load = math = "-"
        problems = ""
        if browser:
            runs = [check_page(html) for _ in range(max(1, args.repeat))]
            r = min(runs, key=lambda x: x["load_ms"])
            load, math = f"{r['load_ms']:.0f}", str(r["math"])
            problems = "; ".join(sorted({p["kind"] for p in r["problems"]})) or "none"
        print(f"{label:32} {mb:6.2f} {best:10.2f} {load:>8} {math:>6}  {problems}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
