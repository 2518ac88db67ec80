"""Vacuity: a proof that says nothing about the system is reported, never passed off as safety
(issue 22).

After an entry is proved, :func:`check_entry` asks whether its runs exist at all — a
satisfiable precondition, a non-empty loop head and ODE domains, a controller that can act —
and whether time can reach the next decision (a certified time-lock search), and returns a
:class:`VacuityReport` that the pipeline keeps on the entry's result.  The entry's status is
never changed here (a vacuous statement is still true, and ``proved``); the gate reads
:func:`gate_failures`.  ``docs/vacuity.md`` says what each check establishes and what not.

``settings.effort`` (``off | quick | full``, the ``--vacuity`` option) is read by the pipeline's
hook; the library default is ``off`` (the command line's is ``quick``), so a program that
proves entries through :mod:`dl.verify` pays for the checks only when it asks for them.
"""
from __future__ import annotations

from dl.vacuity.record import EFFORTS, Check, VacuityReport, gate_failures


import os

ENVIRONMENT = "DL_VACUITY"      # how the choice reaches a worker started afresh (not forked)


class settings:
    """What ``dl verify --vacuity`` chose; set before the run by :func:`chosen`, which also
    puts it in the environment, so a worker process — forked, or started afresh — checks
    with the same effort as the command that started it."""
    effort = os.environ.get(ENVIRONMENT, "off")


class chosen:
    """``with chosen(effort): ...``: the checks' effort for the duration of a command."""

    def __init__(self, effort: str) -> None:
        self.effort = effort

    def __enter__(self):
        self.saved = (settings.effort, os.environ.get(ENVIRONMENT))
        settings.effort = self.effort
        os.environ[ENVIRONMENT] = self.effort
        return self

    def __exit__(self, *exc) -> None:
        settings.effort, env = self.saved
        if env is None:
            os.environ.pop(ENVIRONMENT, None)
        else:
            os.environ[ENVIRONMENT] = env


def check_entry(entry, result, effort: str | None = None,
                timeout: float | None = None) -> VacuityReport | None:
    """The vacuity record of a verified entry, or None (checks off, or not proved: a
    vacuity question is about what a proof says, and an unproved entry says nothing yet)."""
    effort = settings.effort if effort is None else effort
    if effort == "off" or result.status != "proved":
        return None
    if effort not in EFFORTS:
        raise ValueError(f"--vacuity takes off, quick or full, not {effort!r}")
    from dl.vacuity.checks import run_checks
    session = result.session
    if timeout is None:
        timeout = getattr(session, "timeout", 10.0) if session is not None else 10.0
    try:
        saturations = saturation_atoms(entry)
        return run_checks(entry.expanded_problem(), effort, timeout, session, saturations)
    except (Exception, RecursionError) as exc:
        # a check that breaks down shows nothing either way; it never takes the run with it
        return VacuityReport(effort, [Check("precondition", "not shown", "",
                                            f"the vacuity checks stopped: "
                                            f"{type(exc).__name__}: {exc}")])


def saturation_atoms(entry) -> tuple:
    """The domain atoms the model marks ``@saturation(...)`` (definitions expanded)."""
    marked = getattr(entry, "saturations", ()) or ()
    if not marked:
        return ()
    from dl.parse.archive import expand
    return tuple(expand(f, entry.all_definitions()) for f in marked)


__all__ = ["settings", "chosen", "ENVIRONMENT", "check_entry", "saturation_atoms", "Check", "VacuityReport",
           "gate_failures", "EFFORTS"]
