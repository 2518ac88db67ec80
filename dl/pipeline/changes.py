"""``dl verify --changed REV``: which models of a project to verify, so that the gate is never
less strict than ``--all``.

The promise (docs/ci.md): if ``dl verify --all`` passes on REV's tree, then ``--changed REV``
on the working tree fails whenever ``--all`` on the working tree would.  The argument: a
model's verdict is a function of the files its verification reads (the ``.kyx``, its proof
script and whatever that script reads — :mod:`dl.pipeline.reads` records them while it runs —
and dl itself).  A model is skipped only when none of these differs between REV and the
working tree; whenever dl cannot be sure of that, the model is verified:

* git's output is read with ``-z`` (no quoting of unusual names, whatever ``core.quotePath``
  says), renames and deletions with both their paths, untracked files included;
* a model whose proof script was added, changed, deleted or renamed is verified (the path of
  ``proofs/NAME.py`` changed, whichever way);
* a model with a proof script is skipped only if a record of what the script read exists for
  every entry and is true of the working tree (every recorded file has its recorded digest),
  and none of those files changed since REV, none is outside git's knowledge (ignored,
  outside the work tree) and no folder the script listed gained or lost a file; the static
  reading of the script (:func:`dl.pipeline.locate.scripts_affected`) only adds models;
* a change of dl's own code (the running ``dl`` package, and when the project *is* dl's
  checkout its ``pyproject.toml``/``setup.py``/``cli.py``, which pin z3) verifies everything.
  A user's own ``cli.py`` or ``setup.py`` is just a file: it matters only if a script read it.
"""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

from dl.pipeline import reads
from dl.pipeline.locate import ANY, PACKAGE_DIR, project_root, scripts_affected
from dl.records import record

# the checkout's own files that decide what dl does (z3's pin among them)
_CHECKOUT_TOOLKIT = ("pyproject.toml", "setup.py", "cli.py")


@record(frozen=True)
class Changes:
    """What git says changed between a revision and the working tree (absolute paths)."""
    top: Path                     # the work tree's top folder
    changed: frozenset            # modified, added, deleted, both sides of a rename, untracked
    listing: frozenset            # those that add or remove a name in their folder
    known: frozenset              # every path git can compare: tracked now, or untracked

    def __init__(self, top: Path, changed, listing, known) -> None:
        _set = object.__setattr__
        _set(self, "top", top)
        _set(self, "changed", frozenset(changed))
        _set(self, "listing", frozenset(listing))
        _set(self, "known", frozenset(known))


def _git(cwd: Path, *args: str) -> bytes:
    proc = subprocess.run(["git", "-c", "core.quotePath=false", *args], cwd=cwd,
                          capture_output=True)
    if proc.returncode != 0:
        why = proc.stderr.decode("utf-8", "replace").strip() or "failed"
        raise ValueError(f"git {' '.join(args)}: {why}")
    return proc.stdout


def _names(out: bytes) -> list[str]:
    """NUL-separated names as the file system spells them (undecodable bytes kept)."""
    return [os.fsdecode(n) for n in out.split(b"\0") if n]


def git_changes(root: Path, rev: str) -> Changes:
    top_out = _git(root, "rev-parse", "--show-toplevel").strip()
    top = Path(os.fsdecode(top_out)).resolve()
    # --no-relative: paths from the top whatever diff.relative says; -M: a rename is one
    # record with both paths (and the status letter first)
    try:
        fields = _names(_git(top, "diff", "-z", "--name-status", "-M", "--no-relative",
                             "--no-ext-diff", "--ignore-submodules=none", rev, "--"))
    except ValueError as exc:
        shallow = subprocess.run(["git", "rev-parse", "--is-shallow-repository"], cwd=top,
                                 capture_output=True, text=True).stdout.strip() == "true"
        if shallow:                       # a CI checkout without history (fetch-depth: 1)
            raise ValueError(f"{exc} (this clone is shallow: fetch the history, e.g. "
                             f"actions/checkout with fetch-depth: 0)") from None
        raise
    changed, listing = set(), set()
    i = 0
    while i < len(fields):
        status = fields[i]
        # a rename or copy names two paths (from, to), every other status one
        paths = fields[i + 1:i + 3] if status[:1] in ("R", "C") else fields[i + 1:i + 2]
        i += 1 + len(paths)
        for p in paths:
            changed.add(str(top / p))
            if status[:1] != "M":
                listing.add(str(top / p))
    untracked = {str(top / p) for p in _names(_git(top, "ls-files", "-z", "--others",
                                                    "--exclude-standard", "--full-name"))}
    tracked = {str(top / p) for p in _names(_git(top, "ls-files", "-z", "--cached",
                                                  "--full-name"))}
    return Changes(top, changed | untracked, listing | untracked, tracked | untracked)


def _inside(path: str, folder: Path) -> bool:
    return path == str(folder) or path.startswith(str(folder) + os.sep)


def why_verify(model: Path, root: Path, ch: Changes, cache_dir: str | None,
               statically: set[Path]) -> str | None:
    """Why ``model`` (``root/models/NAME.kyx``) must be verified again, or None if nothing
    its verification reads differs between the revision and the working tree."""
    m, script = str(model), root / "proofs" / f"{model.stem}.py"
    if m in ch.changed:
        return "the model changed"
    if m not in ch.known:
        return "the model is not tracked by git (ignored): no revision to compare it with"
    if str(script) in ch.changed:
        return "its proof script was added, changed, deleted or renamed"
    if not script.exists():
        return None                   # proved from the .kyx alone (its tactic, or auto)
    if str(script) not in ch.known:
        return "its proof script is not tracked by git (ignored)"
    read = reads.read_set(cache_dir, root, model, script)
    if isinstance(read, str):
        return read
    files, dirs = read
    for f in sorted(files):
        if f in ch.changed:
            return f"its proof script read {_rel(f, root)}, which changed"
        if not _inside(f, ch.top):
            return f"its proof script read {f}, outside the git work tree"
        if f not in ch.known and os.path.lexists(f):
            return f"its proof script read {_rel(f, root)}, which git does not track"
    for d in sorted(dirs):
        if any(os.path.dirname(p) == d for p in ch.listing):
            return f"its proof script listed {_rel(d, root) or '.'}, where a file was " \
                   f"added, deleted or renamed"
        if not _inside(d, ch.top):
            return f"its proof script listed {d}, outside the git work tree"
    if script in statically:          # a first guess only: it can add a model, never skip one
        return "its proof script loads a changed script (static reading)"
    return None


def _rel(path: str, root: Path) -> str:
    try:
        return Path(path).relative_to(root).as_posix()
    except ValueError:
        return path


def toolkit_changed(root: Path, ch: Changes) -> str | None:
    """The running dl's own files (and, in dl's own checkout, its pins and entry point)."""
    package = PACKAGE_DIR.resolve()
    own = [f for f in ch.changed if _inside(f, package)]
    if package.parent == root:
        own += [f for f in ch.changed if f in {str(root / n) for n in _CHECKOUT_TOOLKIT}]
    return f"dl itself changed ({_rel(sorted(own)[0], root)})" if own else None


def changed_targets(rev: str, root: Path | None = None, cache_dir: str | None = None
                    ) -> tuple[list[str], str, dict[str, str]]:
    """The model files of the project at ``root`` (default: the current project) that
    ``--changed rev`` verifies, a one-line note, and for each the reason."""
    if root is None:
        root = project_root()
        if root is None:
            raise ValueError("not in a project (no models/ folder here or above)")
    root = Path(root).resolve()
    ch = git_changes(root, rev)
    models = sorted((root / "models").glob("*.kyx"))
    toolkit = toolkit_changed(root, ch)
    why: dict[str, str] = {}
    if toolkit:
        why = {str(m): toolkit for m in models}
    else:
        proofs = root / "proofs"
        changed_scripts = {Path(f) for f in ch.changed
                           if os.path.dirname(f) == str(proofs) and f.endswith(".py")}
        statically = scripts_affected(changed_scripts, proofs) if changed_scripts else set()
        statically.discard(ANY)
        for m in models:
            reason = why_verify(m, root, ch, cache_dir, statically)
            if reason:
                why[str(m)] = reason
        # a .kyx elsewhere in the project (not under models/: models/open/ is never part of
        # the gate) that changed is verified too
        for f in sorted(ch.changed):
            if f.endswith(".kyx") and _inside(f, root) and not _inside(f, root / "models") \
                    and os.path.isfile(f):
                why[f] = "the file changed"
    targets = [_shown(f) for f in why]
    note = toolkit or f"{len(targets)} of {len(models)} model(s) to verify since {rev}"
    return targets, note, {_shown(f): r for f, r in why.items()}


def _shown(path: str) -> str:
    try:
        return os.path.relpath(path)
    except ValueError:
        return path


__all__ = ["Changes", "git_changes", "changed_targets", "why_verify", "toolkit_changed"]
