"""Containment: each piece of work that runs the user's code (an entry's proof, which runs its
proof script) runs in a forked child process, and the parent is its watchdog.

Why a process: a proof script is Python and can do anything — ``sys.exit(0)``, ``os._exit``,
raise anything, kill itself, hang.  In the gate's own process any of these ended the run (once
with exit code 0 and no report).  In a child, whatever the script does ends at most the child;
the parent sees a result on the pipe, or none, and the child's exit status, and says which.

The protocol (one pipe per child, from child to parent):

* ``.`` — a beat, a sign of progress: the oracle is about to ask, or has answered, a
  question (:func:`dl.arith.z3bridge.decide` calls :data:`dl.arith.z3bridge.settings.beat`);
* ``R``, a 4-byte length, then ``{"result": ...}`` (or ``{"failed": ...}``) in ``marshal``
  form — the work's outcome, plain data (dicts, lists, strings, numbers: the parent never
  unpickles anything the user's code could have made, and ``marshal`` is built in, where
  ``json`` would cost every ``dl verify`` its import) — then the child exits with status 0.

The parent (:func:`run_contained`) runs up to ``jobs`` children at once and

* kills a child that shows no progress for ``stall`` seconds (the wall-clock cap, enforced
  here even when z3 itself never returns) — the whole process group, so a subprocess the
  script started goes too;
* notices a child that ends without a result (exit status or signal);
* on SIGINT or SIGTERM stops every child at once (SIGKILL to its process group), reaps it,
  and returns with ``interrupted`` set; a second signal kills the children and exits at once
  with ``128 + signal``, whatever the parent was doing.

Children run in their own process group, so a Ctrl-C at the terminal reaches the parent only
(inside z3, z3's own SIGINT handler would turn it into an ``unknown`` answer and the run would
go on); on Linux a child also dies with its parent (``PR_SET_PDEATHSIG``), so even a SIGKILL of
the parent leaves no orphan proving on.

What the parent trusts: the child is a fork of dl's own process and computes its verdict with
dl's own verdict step; the parent checks that what came back is well-formed and about the
work it asked for (the caller checks the rest, see :func:`dl.gate.run`).  Containment protects
the run against a script's accidents and crashes; a script written to lie runs with the user's
rights and could as well edit dl's files (docs/ci.md says so).
"""
from __future__ import annotations

import marshal
import os
import signal
import sys
import time
from collections import deque
from pathlib import Path
from typing import Callable

from dl.records import record

PACKAGE_DIR = Path(__file__).resolve().parent.parent          # .../dl

#: largest result a child may send (a proof of 10,000 obligations is about 3 MB)
MAX_MESSAGE = 256 * 1024 * 1024


@record
class Outcome:
    """What became of one piece of work: ``kind`` is ``"done"`` (``value`` is what the work
    returned), ``"failed"`` (``message`` says why: the child's exception, or how it ended),
    or ``"interrupted"`` (the run was stopped before this work finished)."""
    kind: str
    value: object
    message: str
    internal: bool          # the failure is dl's own (no frame of the user's code in it)

    def __init__(self, kind: str, value: object = None, message: str = "",
                 internal: bool = False) -> None:
        self.kind = kind
        self.value = value
        self.message = message
        self.internal = internal


@record
class RunState:
    """Filled by :func:`run_contained`: which signal stopped the run (0: none)."""
    signal: int

    def __init__(self) -> None:
        self.signal = 0


def can_contain() -> bool:
    return hasattr(os, "fork") and hasattr(os, "setpgid")


def signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


# ───────────────────────────── the child ─────────────────────────────

def describe_exception(exc: BaseException) -> tuple[str, bool]:
    """``(message, internal)``: the exception with the place in the user's code where it
    happened (``file:line: Type: text``), or, when no frame of the traceback is outside dl and
    the Python installation, dl's own deepest frame and ``internal`` True (a bug of dl)."""
    import traceback                  # only when something failed: not at every start
    text = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    if isinstance(exc, SystemExit):
        text = f"the proof script called sys.exit({exc.code!r})"
    if isinstance(exc, SyntaxError) and exc.filename and not _is_ours(exc.filename):
        return f"{exc.filename}:{exc.lineno or 1}: SyntaxError: {exc.msg}", False
    frames = traceback.extract_tb(exc.__traceback__)
    users = [f for f in frames if not _is_ours(f.filename)]
    if users:
        f = users[-1]
        return f"{f.filename}:{f.lineno}: {text}", False
    if frames:
        f = frames[-1]
        return f"internal error at {f.filename}:{f.lineno}: {text}", True
    return f"internal error: {text}", True


def _library_dirs() -> tuple[str, ...]:
    import sysconfig
    found = {str(PACKAGE_DIR)}
    for key in ("stdlib", "platstdlib", "purelib", "platlib"):
        path = sysconfig.get_paths().get(key)
        if path:
            found.add(str(Path(path).resolve()))
    return tuple(sorted(found))


_LIBRARY_DIRS: tuple[str, ...] | None = None


def _is_ours(filename: str) -> bool:
    """A frame of dl itself or of the Python installation (z3, sympy, the standard library)."""
    global _LIBRARY_DIRS
    if _LIBRARY_DIRS is None:
        _LIBRARY_DIRS = _library_dirs()
    if filename.startswith("<"):          # <frozen importlib._bootstrap>, <string>
        return not filename.startswith("<string")
    try:
        path = str(Path(filename).resolve())
    except (OSError, RuntimeError, ValueError):
        return False
    return any(path == d or path.startswith(d + os.sep) for d in _LIBRARY_DIRS)


def _child(work: Callable, task, write_fd: int, parent: int) -> None:
    """In the forked child: never returns (``os._exit``)."""
    status = 0
    try:
        os.setpgid(0, 0)                  # terminal signals reach the parent only
        _die_with(parent)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_DFL)
        if hasattr(signal, "SIGPIPE"):
            signal.signal(signal.SIGPIPE, signal.SIG_IGN)
        from dl.arith import z3bridge

        def beat() -> None:
            os.write(write_fd, b".")
        z3bridge.settings.beat = beat
        try:
            message = {"result": work(task)}
        except BaseException as exc:  # noqa: BLE001 - this is what containment is for
            text, internal = describe_exception(exc)
            message = {"failed": text, "internal": internal}
        body = marshal.dumps(message)
        data = b"R" + len(body).to_bytes(4, "big") + body
        view = memoryview(data)
        while view:
            view = view[os.write(write_fd, view):]
    except BaseException:  # noqa: BLE001 - nothing may escape a forked child
        status = 70
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except BaseException:  # noqa: BLE001
                pass
        os._exit(status)


def _die_with(parent: int) -> None:
    """The child ends when the parent dies (even by SIGKILL): on Linux the kernel kills it
    (``PR_SET_PDEATHSIG``); elsewhere a thread looks for the parent every second."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        armed = libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL) == 0
    except (OSError, AttributeError):
        armed = False
    if os.getppid() != parent:            # the parent died before prctl took effect
        os._exit(70)
    if not armed:
        import threading

        def watch() -> None:
            while os.getppid() == parent:
                time.sleep(1.0)
            os._exit(70)
        threading.Thread(target=watch, name="dl-parent-watch", daemon=True).start()


# ───────────────────────────── the parent ─────────────────────────────

class _Running:
    def __init__(self, key, pid: int, fd: int) -> None:
        self.key = key
        self.pid = pid
        self.fd = fd
        self.pidfd = _pidfd(pid)          # readable once the child has ended (Linux)
        self.buffer = bytearray()
        self.last = time.monotonic()
        self.result: dict | None = None
        self.exited: int | None = None    # the wait status, once reaped
        self.open = True


class _Signals:
    """SIGINT/SIGTERM while children run: the first sets ``caught`` and wakes the loop; a
    second kills every child at once and exits (a second Ctrl-C never waits for anything)."""

    def __init__(self, children: dict) -> None:
        self.caught = 0
        self.children = children
        self.saved: dict = {}
        self.wake_r, self.wake_w = os.pipe()
        os.set_blocking(self.wake_w, False)
        os.set_blocking(self.wake_r, False)

    def install(self) -> None:
        import threading
        if threading.current_thread() is not threading.main_thread():
            return                       # signal handlers can only be set there
        for sig in (signal.SIGINT, signal.SIGTERM):
            self.saved[sig] = signal.signal(sig, self._handle)

    def restore(self) -> None:
        for sig, handler in self.saved.items():
            signal.signal(sig, handler)
        os.close(self.wake_r)
        os.close(self.wake_w)

    def _handle(self, signum, frame) -> None:
        if self.caught:
            for child in list(self.children.values()):
                _kill(child.pid)
            os._exit(128 + signum)
        self.caught = signum
        try:
            os.write(self.wake_w, b"!")
        except OSError:
            pass


def _kill(pid: int) -> None:
    for target in (lambda: os.killpg(pid, signal.SIGKILL), lambda: os.kill(pid, signal.SIGKILL)):
        try:
            target()
        except OSError:
            pass


def run_contained(tasks: list, work: Callable, jobs: int, stall: float,
                  on_start: Callable | None = None, on_done: Callable | None = None,
                  state: RunState | None = None) -> dict:
    """Run ``work(task)`` for every ``(key, task)`` in ``tasks``, each in its own forked child,
    at most ``jobs`` at once, in order.  ``work`` returns plain data (what ``marshal`` writes:
dicts, lists, strings, numbers).  Returns ``{key:
    Outcome}`` for every key.  ``stall``: seconds without a sign of progress after which a
    child is killed.  ``on_start(key)`` / ``on_done(key, outcome)`` are called in the parent."""
    import selectors                  # only a run needs it: not at every start
    state = state if state is not None else RunState()
    outcomes: dict = {}
    pending = deque(tasks)
    running: dict[int, _Running] = {}
    selector = selectors.DefaultSelector()
    signals = _Signals(running)
    selector.register(signals.wake_r, selectors.EVENT_READ, None)
    signals.install()
    parent = os.getpid()
    try:
        while (pending or running) and not signals.caught:
            while pending and len(running) < max(1, jobs) and not signals.caught:
                key, task = pending.popleft()
                if on_start:
                    on_start(key)
                child = _start(work, task, key, parent)
                running[child.pid] = child
                selector.register(child.fd, selectors.EVENT_READ, child)
                if child.pidfd is not None:
                    selector.register(child.pidfd, selectors.EVENT_READ, "ended")
            if signals.caught:
                break
            now = time.monotonic()
            # without a pidfd, a child's end is noticed by polling
            poll = 0.25 if all(c.pidfd is not None for c in running.values()) else 0.02
            wait = min([c.last + stall - now for c in running.values()] + [poll])
            for sel_key, _ in selector.select(max(0.0, wait)):
                if sel_key.data is None:
                    _drain(signals.wake_r)
                elif sel_key.data == "ended":
                    pass                  # reaped below
                else:
                    _read(sel_key.data, selector)
            now = time.monotonic()
            for child in list(running.values()):
                if child.exited is None:
                    try:
                        got, status = os.waitpid(child.pid, os.WNOHANG)
                    except ChildProcessError:       # reaped elsewhere: its status is lost
                        got, status = child.pid, 255 << 8
                    if got:
                        child.exited = status
                if child.exited is not None and child.open:
                    _read(child, selector)
                if child.exited is not None or now - child.last > stall:
                    outcome = _finish(child, selector, stall, now - child.last > stall
                                      and child.exited is None)
                    del running[child.pid]
                    outcomes[child.key] = outcome
                    if on_done:
                        on_done(child.key, outcome)
        if signals.caught:
            state.signal = signals.caught
            why = f"the run was interrupted ({signal_name(signals.caught)}) before this " \
                  f"entry was verified"
            for child in list(running.values()):
                _kill(child.pid)
            for child in list(running.values()):
                _reap(child, selector)
                outcomes[child.key] = Outcome("interrupted", message=why)
            running.clear()
            for key, _ in pending:
                outcomes[key] = Outcome("interrupted", message=why)
            pending.clear()
    finally:
        for child in list(running.values()):     # an exception of our own: leave no child
            _kill(child.pid)
            _reap(child, selector)
        signals.restore()
        selector.close()
    return outcomes


def _start(work: Callable, task, key, parent: int) -> _Running:
    read_fd, write_fd = os.pipe()
    for stream in (sys.stdout, sys.stderr):       # else the child would print them again
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    pid = os.fork()
    if pid == 0:
        os.close(read_fd)
        _child(work, task, write_fd, parent)
    os.close(write_fd)
    try:
        os.setpgid(pid, pid)              # also here: no race with a signal sent right now
    except OSError:
        pass
    os.set_blocking(read_fd, False)
    return _Running(key, pid, read_fd)


def _pidfd(pid: int) -> int | None:
    try:
        return os.pidfd_open(pid)
    except (AttributeError, OSError):
        return None


def _drain(fd: int) -> None:
    try:
        while os.read(fd, 4096):
            pass
    except (BlockingIOError, OSError):
        pass


def _read(child: _Running, selector) -> None:
    """Read what the child sent; a beat renews its deadline, a result is kept."""
    while child.open:
        try:
            data = os.read(child.fd, 1 << 16)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:
            selector.unregister(child.fd)
            os.close(child.fd)
            child.open = False
            return
        child.last = time.monotonic()
        child.buffer += data
        if len(child.buffer) > MAX_MESSAGE:
            _kill(child.pid)
            child.buffer.clear()
            child.result = {"failed": f"the proof process sent more than {MAX_MESSAGE} bytes"}
            continue
        _parse_frames(child)


def _parse_frames(child: _Running) -> None:
    """Beats and the result out of the child's bytes (a frame may arrive in pieces)."""
    buf = child.buffer
    at = 0
    while at < len(buf):
        if buf[at:at + 1] == b".":
            at += 1
            continue
        if buf[at:at + 1] != b"R":
            child.result = {"failed": "the proof process sent something that is not a result"}
            at = len(buf)
            break
        if len(buf) < at + 5:
            break
        size = int.from_bytes(buf[at + 1:at + 5], "big")
        if len(buf) < at + 5 + size:
            break
        try:
            message = marshal.loads(bytes(buf[at + 5:at + 5 + size]))
        except (ValueError, EOFError, TypeError):
            message = None
        if isinstance(message, dict) and ("result" in message or "failed" in message):
            child.result = message
        else:
            child.result = {"failed": "the proof process sent a malformed result"}
        at += 5 + size
    del buf[:at]


def _reap(child: _Running, selector) -> None:
    if child.pidfd is not None:
        selector.unregister(child.pidfd)
        os.close(child.pidfd)
        child.pidfd = None
    if child.open:
        selector.unregister(child.fd)
        os.close(child.fd)
        child.open = False
    if child.exited is None:
        try:
            child.exited = os.waitpid(child.pid, 0)[1]
        except ChildProcessError:
            child.exited = 0
    _kill(child.pid)                      # the group: whatever the script left behind


def _finish(child: _Running, selector, stall: float, stalled: bool) -> Outcome:
    if stalled:
        _kill(child.pid)
    _reap(child, selector)
    if stalled:
        return Outcome("failed", message=f"stopped by the watchdog: no progress for "
                                         f"{stall:g} s (no arithmetic question asked or "
                                         f"answered within the wall-clock cap, 50 x "
                                         f"--timeout, and a margin)")
    status = child.exited
    message = child.result
    if message is not None and "result" in message and os.WIFEXITED(status) \
            and os.WEXITSTATUS(status) == 0:
        return Outcome("done", message["result"])
    if message is not None and "failed" in message:
        return Outcome("failed", message=str(message["failed"]),
                       internal=bool(message.get("internal")))
    if os.WIFSIGNALED(status):
        how = f"was killed by {signal_name(os.WTERMSIG(status))}"
    else:
        how = f"exited with status {os.WEXITSTATUS(status)}"
    return Outcome("failed", message=f"the proof process {how} before giving a verdict "
                                     f"(os._exit, a signal, or a crash in the proof script "
                                     f"or in z3)")
