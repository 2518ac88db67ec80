"""Writing reports so that one failed write loses nothing else.

A CI run's reports go to several places — standard output (text, or ``--json -``), a JSON
file, a JUnit file.  Each write here is on its own: standard output closed early
(``dl verify --all | head -1``) or full (``/dev/full``), or an unwritable report path, gives
one line on standard error and the other reports are still written.  :class:`Reports`
remembers which reports were lost, so the command can exit with the documented code.
"""
from __future__ import annotations

import errno
import os
import sys


class Reports:
    """The report writers of one command, and what could not be written."""

    def __init__(self, command: str) -> None:
        self.command = command
        self.lost: list[str] = []         # reports that could not be written (exit code 2)
        self.stdout_closed = False        # the reader went away: further text is dropped

    def out(self, text: str, report: bool = False) -> None:
        """Print ``text`` to standard output.  ``report``: it is a report the user asked for
        (``--json -``), so losing it is an error; plain text to a reader that stopped reading
        (``| head``) is not."""
        if self.stdout_closed:
            if report:
                self.lost.append("standard output")
            return
        try:
            sys.stdout.write(text + "\n")
            sys.stdout.flush()
        except (OSError, ValueError) as exc:
            self._stdout_failed(exc, report)

    def _stdout_failed(self, exc: BaseException, report: bool) -> None:
        closed = isinstance(exc, BrokenPipeError) or getattr(exc, "errno", None) == errno.EPIPE
        self.stdout_closed = True
        _silence_stdout()
        if not closed:
            why = getattr(exc, "strerror", None) or str(exc)
            err(f"{self.command}: cannot write to standard output: {why}")
            self.lost.append("standard output")
        elif report:
            err(f"{self.command}: standard output was closed before the report was written")
            self.lost.append("standard output")

    def file(self, path: str, text: str, what: str) -> None:
        """Write ``text`` to ``path`` (atomically: a reader never sees half a report, and a
        failed write leaves no partial file)."""
        import stat
        tmp = f"{path}.{os.getpid()}.tmp"
        try:
            try:
                mode = os.stat(path).st_mode
            except FileNotFoundError:
                mode = stat.S_IFREG
            if stat.S_ISDIR(mode):
                raise IsADirectoryError(errno.EISDIR, "is a directory")
            if not stat.S_ISREG(mode):            # /dev/stdout, a pipe: written as it is
                tmp = None
                with open(path, "w", encoding="utf-8") as fh:
                    fh.write(text)
                return
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(text)
            os.replace(tmp, path)
        except OSError as exc:
            try:
                if tmp is not None:
                    os.unlink(tmp)
            except OSError:
                pass
            err(f"{self.command}: cannot write the {what} to {path}: "
                f"{exc.strerror or exc}")
            self.lost.append(path)


def err(text: str) -> None:
    """One line to standard error (which may be closed too: then nothing)."""
    try:
        print(text, file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


def _silence_stdout() -> None:
    """Point file descriptor 1 at /dev/null, so that Python's final flush at exit does not
    fail again (Python's documented recipe for a closed pipe)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass
