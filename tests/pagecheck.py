"""Open a ``dl explain`` page in headless Chromium and measure what a student would meet.

No driver library and nothing downloaded: Debian's ``chromium`` runs with ``--dump-dom`` on a
copy of the page with one inline script added, which (after the page has loaded and been laid
out) checks the page and writes its findings into the DOM as JSON; the dumped DOM is read back.

What the script checks, with every closed ``<details>`` left closed (what a reader sees first):

* nothing is wider than the viewport unless it sits in a box that scrolls sideways, and
  nothing in such a box starts left of the box (at ``scrollLeft = 0`` that part could never be
  reached: the centred-flex-row bug);
* no formula box that scrolls sideways (``.w``) or figure (``.fig``) cuts its content
  vertically;
* the summary's link to the first failing step leads to an element that exists and is shown
  after following the link (its ``<details>`` ancestors opened by the browser);
* how many ``<math>`` elements the page has, and how long the load and first layout took.

Used by tests/test_explain_browser.py (verdicts) and bench/explain_pages.py (times).
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--disable-dev-shm-usage", "--hide-scrollbars"]

CHECK_JS = r"""
<script id="dl-pagecheck">
window.addEventListener("load", () => {
  const t0 = performance.now();
  const vw = document.documentElement.clientWidth;
  document.body.offsetHeight;                       // force the first layout
  const laidOut = performance.now();
  const out = {problems: [], math: document.getElementsByTagName("math").length,
               load_ms: laidOut, layout_ms: laidOut - t0, viewport: vw,
               page_width: document.documentElement.scrollWidth, elements: 0};
  const say = (kind, e, extra) => {
    if (out.problems.length < 40) {
      let where = e.id ? "#" + e.id : "";
      for (let p = e; p && !where; p = p.parentElement) if (p.id) where = "in #" + p.id;
      out.problems.push({kind, tag: e.tagName.toLowerCase(), cls: String(e.className || ""),
                         where, text: (e.textContent || "").slice(0, 80), extra});
    }
  };
  const scroller = new Map();                        // element -> nearest scrolling ancestor
  const scrollerOf = (e) => {
    const p = e.parentElement;
    if (!p || p === document.body) return null;
    if (scroller.has(p)) return scroller.get(p);
    const ox = getComputedStyle(p).overflowX;
    const s = ox !== "visible" ? p : scrollerOf(p);
    scroller.set(p, s);
    return s;
  };
  const walk = (e) => {
    for (const c of e.children) {
      if (c.tagName === "SCRIPT" || c.tagName === "STYLE") continue;
      out.elements++;
      if (c.tagName === "math") out.shown_math = (out.shown_math || 0) + 1;
      const r = c.getBoundingClientRect();
      if (r.width || r.height) {
        const s = scrollerOf(c);
        if (s) {
          const sr = s.getBoundingClientRect();
          if (r.left < sr.left - 1) say("starts left of its scroll box: cannot be reached", c,
                                        Math.round(sr.left - r.left) + "px");
          if (getComputedStyle(s).overflowX === "hidden" && r.right > sr.right + 1)
            say("clipped on the right", c, Math.round(r.right - sr.right) + "px");
        } else if (r.left < -1 || r.right > vw + 1) {
          say("wider than the viewport", c, Math.round(r.right - vw) + "px");
        } else if (c.clientWidth > 0 && c.scrollWidth > c.clientWidth + 1
                   && getComputedStyle(c).overflowX === "visible"
                   && r.left + c.scrollWidth > vw + 1) {
          // its text runs out of it (an unbreakable line) and out of the page
          say("wider than the viewport", c, Math.round(r.left + c.scrollWidth - vw) + "px");
        }
        if ((c.classList.contains("w") || c.classList.contains("fig"))
            && c.scrollHeight > c.clientHeight + 2)
          say("formula cut vertically", c, (c.scrollHeight - c.clientHeight) + "px");
      }
      // closed <details>: only its summary is shown
      if (c.tagName === "DETAILS" && !c.open) {
        const s = c.querySelector(":scope > summary");
        if (s) walk({children: [s]});
        continue;
      }
      walk(c);
    }
  };
  walk(document.body);
  if (out.page_width > vw + 1) say("the page scrolls sideways", document.body, out.page_width - vw + "px");
  const link = document.querySelector(window.DL_FOLLOW || ".summary a[href^='#']");
  out.summary_link = link ? link.getAttribute("href") : null;
  if (link) {
    link.click();
    const target = document.getElementById(link.getAttribute("href").slice(1));
    out.link_target = !!target;
    if (target) {
      const r = target.getBoundingClientRect();
      out.link_target_shown = target.getClientRects().length > 0 && r.height > 0;
      out.link_target_in_view = r.top >= -1 && r.top < window.innerHeight;
      out.link_target_text = (target.textContent || "").slice(0, 200);
    }
  }
  out.check_ms = performance.now() - t0;
  const pre = document.createElement("pre");
  pre.id = "dl-pagecheck-result";
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>
"""


def chromium() -> str | None:
    """The Chromium binary, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    p = Path("/usr/bin/chromium")
    return str(p) if p.exists() else None


def _run(browser: str, args: list, timeout: float) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory(prefix="dl-chromium-") as profile:
        return subprocess.run([browser, *FLAGS, f"--user-data-dir={profile}", *args],
                              capture_output=True, text=True, timeout=timeout,
                              env={**os.environ, "HOME": profile})


def check_page(html: str, *, width: int = 1200, height: int = 900, timeout: float = 300,
               follow: str | None = None) -> dict:
    """Load ``html`` in headless Chromium and return the script's findings (see above), plus
    ``wall_s``: the browser's whole run, start-up included.  ``follow``: a CSS selector of the
    link to follow (default: the summary's link to the first failing step)."""
    browser = chromium()
    if browser is None:
        raise RuntimeError("no chromium")
    with tempfile.TemporaryDirectory(prefix="dl-page-") as d:
        page = Path(d) / "page.html"
        script = CHECK_JS
        if follow:
            script = f"<script>window.DL_FOLLOW = {json.dumps(follow)};</script>" + script
        page.write_text(html.replace("</body>", script + "</body>", 1), encoding="utf-8")
        t = time.perf_counter()
        proc = _run(browser, [f"--window-size={width},{height}", "--dump-dom",
                              page.as_uri()], timeout)
        wall = time.perf_counter() - t
    m = re.search(r'<pre id="dl-pagecheck-result">(.*?)</pre>', proc.stdout, re.S)
    if not m:
        raise RuntimeError(f"chromium gave no result (exit {proc.returncode}): "
                           f"{proc.stderr[-800:]}")
    import html as _html
    out = json.loads(_html.unescape(m.group(1)))
    out["wall_s"] = wall
    return out


def screenshot(html_path: Path, png: Path, *, width: int = 1200, height: int = 2000,
               timeout: float = 300) -> None:
    browser = chromium()
    if browser is None:
        raise RuntimeError("no chromium")
    _run(browser, [f"--window-size={width},{height}", f"--screenshot={png}",
                   Path(html_path).resolve().as_uri()], timeout)


def dump_url(url: str, *, width: int = 1200, height: int = 900, timeout: float = 300) -> str:
    """The DOM of ``url`` after it has loaded in headless Chromium (``--dump-dom``)."""
    browser = chromium()
    if browser is None:
        raise RuntimeError("no chromium")
    proc = _run(browser, [f"--window-size={width},{height}", "--dump-dom", url], timeout)
    return proc.stdout
