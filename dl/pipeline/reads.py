"""What a proof script read: recorded while it runs, kept beside the proof cache, and read
back by ``dl verify --changed``.

Why a record and not a reading of the source: a script can load a helper in more ways than
any static reading follows (``load_proof_module`` through an alias or with a computed name,
``importlib``, ``runpy``, ``import helper`` after ``sys.path.insert``, ``open()`` of a data
file).  Whatever way it takes, Python opens the file, and every open is an audit event
(:pep:`578`).  So while a work item runs (its script loaded and its entry proved), an audit
hook notes every file opened for reading and every folder listed; a compiled ``.pyc`` counts
as its source.  Modules the item imports from the project are forgotten after it, so the next
item imports them again and its record sees them too; a project module imported before the
run began (none, from the command line) counts as read by every item.

What is *not* recorded (the installed environment, which ``--changed`` does not follow):
files under the Python installation and ``site-packages``, dl's own package (a change of dl
re-verifies everything when the project is dl), the proof cache, ``/dev``, ``/proc``,
``/sys``.  Reads by C code that bypasses Python's ``open`` (a C extension's own ``fopen``),
and decisions taken on a file's mere existence (``os.path.exists``), are not seen either.
An item that starts a process, loads a C library of its own or opens a connection gets no
record at all (what it read is not known), so ``--changed`` always verifies its model.

A record says: "with these files having these contents (SHA-256), the item read exactly
these files and no others" — a script is a deterministic function of what it reads, so the
record holds for any tree where those files have those contents.  It is written only for an
entry that was proved, keyed by (model path in the project, entry position, digest of the
script, digest of the recording code), and authenticated by an HMAC under the user's proof-
cache key (``dl.arith.cache``), so a record in a shared or shipped cache folder is believed
only if this user's dl wrote it.
"""
from __future__ import annotations

import hmac
import json
import os
import sys
from pathlib import Path

from dl.digest import sha256
from dl.pipeline.locate import PACKAGE_DIR

FORMAT = 1
ABSENT = "absent"           # the digest of a file that was tried but does not exist


class ReadRecorder:
    """The files opened for reading and the folders listed while it is active (absolute,
    normalised paths), minus the installed environment (see the module docstring)."""

    def __init__(self, ignore: list[str], root: str = "") -> None:
        self.files: set[str] = set()
        self.dirs: set[str] = set()
        self.opaque = ""          # set when the code did something whose reads dl cannot see
        # a folder that holds the project is never left out as a whole (a project under
        # sys.prefix, say /usr/local/app, or --cache . would otherwise record nothing)
        inside = (os.path.abspath(root) + os.sep) if root else ""
        self._inside = inside
        self._ignore = tuple(d for d in (os.path.abspath(p).rstrip(os.sep) + os.sep
                                         for p in ignore if p)
                             if not (inside and inside.startswith(d)))
        self.search_path = frozenset(os.path.abspath(p or ".") for p in sys.path
                                     if isinstance(p, str))

    def _keep(self, path) -> str | None:
        if isinstance(path, int):
            return None                       # an already open descriptor
        try:
            p = os.path.abspath(os.fsdecode(path))
        except (TypeError, ValueError):
            return None
        if (p + os.sep).startswith(self._ignore):
            return None
        return p

    def opened(self, path, mode, flags) -> None:
        # builtins.open and io.open_code give a mode string, os.open gives None and flags
        if isinstance(mode, str):
            if "r" not in mode and "+" not in mode:
                return                        # written, not read
        elif isinstance(flags, int) and flags & os.O_ACCMODE == os.O_WRONLY:
            return
        p = self._keep(path)
        if p is None:
            return
        if os.sep + "__pycache__" + os.sep in p and p.endswith(".pyc"):
            import importlib.util
            try:
                p = importlib.util.source_from_cache(p)
            except ValueError:
                pass
        self.files.add(p)

    def listed(self, path) -> None:
        p = self._keep(path if path is not None else ".")
        if p is None:
            return
        if p in self.search_path and not (p + os.sep).startswith(self._inside or "\0") \
                and _by_the_import_system():
            # the import system looks for every module it loads in each folder of the path
            # dl started with: outside the project that is the environment, like the
            # installed packages.  A folder of the project on that path (the working
            # directory, with `python -m dl`) counts: a file added there could be imported
            # where an import failed before
            return
        self.dirs.add(p)


def _by_the_import_system() -> bool:
    """Is the folder being listed by importlib's path finder (not by the script itself)?"""
    frame = sys._getframe(3)
    for _ in range(4):
        if frame is None:
            return False
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


# the active recorder: a module global, not a thread-local, because the hook runs on every
# audit event of the process (``id()`` raises one: 276,000 in a ``dl verify --all``)
_current: ReadRecorder | None = None
_hooked = False


# what a script can read through without an "open" event: another program, C code of its
# own, the network — after one of these, the item's reads are not known, and no record is kept
_OPAQUE = {"subprocess.Popen": "started a process", "os.system": "started a process",
           "os.exec": "started a program", "os.posix_spawn": "started a process",
           "os.spawn": "started a process", "os.fork": "forked",
           "ctypes.dlopen": "loaded a C library", "socket.connect": "opened a connection"}


def _hook(event: str, args: tuple) -> None:
    rec = _current
    if rec is None:
        return
    if event == "open":
        rec.opened(*args[:3]) if len(args) >= 3 else rec.opened(args[0], "r", 0)
    elif event in ("os.listdir", "os.scandir"):
        rec.listed(args[0] if args else None)
    elif event == "glob.glob" and args:
        rec.listed(os.path.dirname(os.fsdecode(args[0])) or ".")
    elif event == "sqlite3.connect" and args:
        rec.opened(args[0], "r", 0)
    elif event in _OPAQUE and not rec.opaque:
        rec.opaque = _OPAQUE[event]


_ENVIRONMENT: list[str] = []


def _environment_dirs() -> list[str]:
    """Folders of the installed environment: never part of a record (found once a process)."""
    if not _ENVIRONMENT:
        _ENVIRONMENT.extend(_find_environment_dirs())
    return _ENVIRONMENT


def _find_environment_dirs() -> list[str]:
    import site
    import sysconfig
    dirs = {sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix,
            str(PACKAGE_DIR), "/dev", "/proc", "/sys"}
    paths = sysconfig.get_paths()
    dirs.update(paths[k] for k in ("stdlib", "platstdlib", "purelib", "platlib") if k in paths)
    try:
        dirs.update(site.getsitepackages())
        dirs.add(site.getusersitepackages())
    except AttributeError:                    # a virtualenv's old site module
        pass
    dirs.update(p for p in sys.path if p and ("site-packages" in p or "dist-packages" in p))
    return sorted(os.path.abspath(d) for d in dirs if d)


class recording:
    """``with recording(root, ignore=[...]) as rec:`` — note what the code inside reads.  On exit,
    the project modules the code imported are dropped from ``sys.modules`` (so the next
    recording sees them loaded again) and ``sys.path`` is restored."""

    def __init__(self, root: Path, ignore: list[str] = ()) -> None:
        self._root = str(Path(root).resolve())
        self.recorder = ReadRecorder([*_environment_dirs(), *ignore], self._root)

    def __enter__(self) -> ReadRecorder:
        global _hooked
        if not _hooked:
            sys.addaudithook(_hook)           # once per process; it cannot be removed
            _hooked = True
        import importlib
        importlib.invalidate_caches()         # a folder's listing is read afresh, not remembered
        self._modules = set(sys.modules)
        self._path = list(sys.path)
        # a project module imported before (none from the command line) is read by everyone
        # (what the program that runs dl imported from elsewhere is its environment)
        for module in list(sys.modules.values()):
            self._note_module(module)
        global _current
        _current = self.recorder
        return self.recorder

    def _note_module(self, module) -> None:
        f = getattr(module, "__file__", None)
        if isinstance(f, str) and f.startswith(self._root):     # (most are elsewhere)
            p = self.recorder._keep(f)
            if p is not None and (p + os.sep).startswith(self._root + os.sep):
                self.recorder.files.add(p)

    def __exit__(self, *exc) -> None:
        global _current
        _current = None
        for name in set(sys.modules) - self._modules:
            module = sys.modules.get(name)
            f = getattr(module, "__file__", None)
            if isinstance(f, str) and self.recorder._keep(f) is not None:
                self.recorder.files.add(self.recorder._keep(f))
                del sys.modules[name]         # imported by this item: the next loads it again
        sys.path[:] = self._path


# ───────────────────────────── the records ─────────────────────────────

def file_digest(path: str) -> str:
    try:
        with open(path, "rb") as fh:
            return sha256(fh.read()).hexdigest()
    except FileNotFoundError:
        return ABSENT
    except OSError:
        return "unreadable"


def listing_digest(path: str) -> str:
    try:
        names = sorted(os.listdir(path))
    except FileNotFoundError:
        return ABSENT
    except OSError:
        return "unreadable"
    return sha256("\0".join(names).encode("utf-8", "surrogateescape")).hexdigest()


def _shown(path: str, root: Path) -> str:
    """Inside the project: relative to it (POSIX); outside: absolute."""
    try:
        return Path(path).relative_to(root).as_posix()
    except ValueError:
        return path


def _absolute(path: str, root: Path) -> str:
    return path if os.path.isabs(path) else str(root / path)


_CODE_DIGEST: list[str] = []


def _code_digest() -> str:
    """Of the code that loads scripts and records their reads: a record made by other code is
    not this code's record."""
    if not _CODE_DIGEST:
        h = sha256()
        for name in ("reads.py", "locate.py"):
            h.update((Path(__file__).with_name(name)).read_bytes())
        _CODE_DIGEST.append(h.hexdigest())
    return _CODE_DIGEST[0]


def _key(model: str, position: int, script_digest: str) -> str:
    return sha256(f"dl-reads\0{FORMAT}\0{_code_digest()}\0{model}\0{position}\0"
                  f"{script_digest}".encode("utf-8", "surrogateescape")).hexdigest()


def records_dir(cache_dir: str | None) -> Path:
    """Beside the proof cache's answers: ``DIR/reads`` for ``--cache DIR``, else in the
    user's answers folder (``~/.cache/dl-verify/answers/reads``), also with ``--no-cache``
    (a record is not an answer: it never decides a verdict)."""
    if cache_dir:
        return Path(cache_dir) / "reads"
    from dl.arith.cache import default_answers_dir
    return default_answers_dir() / "reads"


def _mac(key: bytes, body: dict) -> str:
    import hashlib
    text = json.dumps({k: v for k, v in body.items() if k != "mac"}, sort_keys=True)
    return hmac.new(key, b"dl-reads\n" + text.encode("utf-8", "surrogateescape"),
                    hashlib.sha256).hexdigest()


_KEYS: dict[str, bytes] = {}


def _user_key() -> bytes:
    """The user's cache key (read once a process for each cache home)."""
    from dl.arith.cache import load_user_key, user_cache_home
    home = str(user_cache_home())
    if home not in _KEYS:
        _KEYS[home] = load_user_key()
    return _KEYS[home]


def store(cache_dir: str | None, root: Path, model: Path, position: int, entries: int,
          script: Path, rec: ReadRecorder) -> None:
    """Keep what the item (``model``'s entry ``position`` of ``entries``, proved by
    ``script``) read.  Never fails the run: a record that cannot be written is a record that
    is missing, and a missing record makes ``--changed`` verify the model."""
    if rec.opaque:
        return                                # its reads are not known: no record
    try:
        root = root.resolve()
        # symbolic links resolved here, once per file (not in the hook, on every open): git
        # names files by their real paths, and a path that is not one of them counts as
        # unknown to git, which verifies the model every time
        files = {os.path.realpath(f) for f in rec.files} | \
            {str(model.resolve()), str(script.resolve())}
        dirs = {os.path.realpath(d) for d in rec.dirs}
        body = {"format": FORMAT, "model": _shown(str(model.resolve()), root),
                "position": position, "entries": entries,
                "files": {_shown(f, root): file_digest(f) for f in sorted(files)},
                "dirs": {_shown(d, root): listing_digest(d) for d in sorted(dirs)}}
        body["mac"] = _mac(_user_key(), body)
        where = records_dir(cache_dir)
        where.mkdir(parents=True, exist_ok=True)
        path = where / (_key(body["model"], position, body["files"][_shown(
            str(script.resolve()), root)]) + ".json")
        text = json.dumps(body, indent=1, ensure_ascii=True)
        try:
            if path.read_text(encoding="utf-8") == text:
                return                        # a warm run: the same record, kept as it is
        except (OSError, ValueError):
            pass
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except (OSError, ValueError):
        pass


def load(cache_dir: str | None, root: Path, model: Path, script: Path, position: int
         ) -> dict | str:
    """The record of entry ``position`` of ``model`` proved by ``script`` as they are now, if
    there is one, authentic and still true of the working tree (every recorded file and
    folder has the recorded digest); else why not (a string)."""
    root = root.resolve()
    model_rel = _shown(str(model.resolve()), root)
    script_digest = file_digest(str(script))
    path = records_dir(cache_dir) / (_key(model_rel, position, script_digest) + ".json")
    try:
        body = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return f"no record of what its proof script read (entry {position}) for this script"
    except (OSError, ValueError):
        return f"the record of what its proof script read (entry {position}) is unreadable"
    try:
        if not (isinstance(body, dict) and body.get("format") == FORMAT
                and body.get("model") == model_rel and body.get("position") == position
                and isinstance(body.get("entries"), int)
                and isinstance(body.get("files"), dict) and isinstance(body.get("dirs"), dict)
                and isinstance(body.get("mac"), str)
                and hmac.compare_digest(body["mac"], _mac(_user_key(), body))):
            return f"the record of what its proof script read (entry {position}) fails " \
                   f"its check (edited, or written with another key)"
        for f, digest in body["files"].items():
            if file_digest(_absolute(f, root)) != digest:
                return f"its proof script read {f}, which is not as recorded"
        for d, digest in body["dirs"].items():
            if listing_digest(_absolute(d, root)) != digest:
                return f"its proof script listed {d}, which is not as recorded"
    except (OSError, TypeError, AttributeError):
        return f"the record of what its proof script read (entry {position}) is malformed"
    return body


def read_set(cache_dir: str | None, root: Path, model: Path, script: Path
             ) -> tuple[set[str], set[str]] | str:
    """Everything the model's entries read (absolute files, absolute folders), from records
    valid for the working tree — or, when a record is missing or stale, why (a string)."""
    first = load(cache_dir, root, model, script, 0)
    if isinstance(first, str):
        return first
    files, dirs = set(), set()
    for position in range(first["entries"]):
        body = first if position == 0 else load(cache_dir, root, model, script, position)
        if isinstance(body, str):
            return body
        if body["entries"] != first["entries"]:
            return "its records disagree about the number of entries"
        files |= {_absolute(f, root.resolve()) for f in body["files"]}
        dirs |= {_absolute(d, root.resolve()) for d in body["dirs"]}
    return files, dirs


__all__ = ["ReadRecorder", "recording", "store", "load", "read_set", "records_dir"]
