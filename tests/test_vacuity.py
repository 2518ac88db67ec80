"""Vacuity (issue 22): a proof that says nothing about the system is reported, never passed off
as safety.  The planted models of ``tests/corpus/vacuity/models/`` are each flagged, with
evidence that is checked here again exactly, and each is run through the gate (exit codes);
the project's own models are not flagged; the machinery refuses what it cannot certify."""
from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import pytest

from dl import vacuity
from dl.arith.exact import eval_formula, eval_term
from dl.parse import ParseError, parse_archive, parse_formula
from dl.vacuity.checks import kernel_proves, run_checks
from dl.vacuity.record import Check, VacuityReport, gate_failures
from dl.verify import read_archive

ROOT = Path(__file__).resolve().parent.parent
PLANTED = ROOT / "tests" / "corpus" / "vacuity" / "models"


def checks_of(path: Path, index: int = 0, effort: str = "quick") -> VacuityReport:
    archive, failed = read_archive(path)
    assert failed is None, failed
    entry = archive.entries[index]
    return run_checks(entry.expanded_problem(), effort, 10.0, None,
                      vacuity.saturation_atoms(entry))


def by_status(report: VacuityReport, status: str) -> list[Check]:
    return [c for c in report.checks if c.status == status]


def gate(*argv: str) -> int:
    from dl.cli import main
    return main(["verify", *argv, "--quiet", "--no-cache"])


def exact(witness: dict[str, str]) -> dict[str, Fraction]:
    return {k: Fraction(v) for k, v in witness.items()}


# ── the planted models: each flagged ──

def test_unsatisfiable_precondition_is_vacuous():
    r = checks_of(PLANTED / "unsat_precondition.kyx")
    [c] = r.vacuous
    assert c.kind == "precondition" and "kernel proves ¬Pre" in c.detail
    assert "unsatisfiable" in r.note()


def test_precondition_is_read_with_its_definitions_expanded():
    [c] = checks_of(PLANTED / "defined_unsat_precondition.kyx").vacuous
    assert c.kind == "precondition" and "v > V & v < V" in c.subject


def test_domain_false_where_the_ode_starts_is_vacuous():
    r = checks_of(PLANTED / "domain_false_at_start.kyx")
    assert [c.kind for c in r.vacuous] == ["domain"]
    # the precondition and the controller do have runs: witnesses, checked exactly here again
    pre = [c for c in r.checks if c.kind == "precondition"][0]
    assert pre.status == "witness" and eval_formula(parse_formula("x = 0"), exact(pre.witness))


def test_controller_whose_branches_all_fail_is_vacuous():
    r = checks_of(PLANTED / "controller_deadlock.kyx")
    assert [c.kind for c in r.vacuous] == ["controller"]
    # the ODE after a controller that never passes is not reported as a second finding
    dom = [c for c in r.checks if c.kind == "domain"][0]
    assert dom.status == "not applicable"


def test_time_locked_follower_is_certified_at_fvy_equal_V():
    """The issue's planted model: complete2d_accel whose y rule keeps fay := FA at fvy = V."""
    r = checks_of(PLANTED / "complete2d_accel_timelock.kyx")
    assert not r.vacuous
    [c] = r.time_locks
    assert c.subject.startswith("fvy <= V blocks at fvy = V with fvy' = ")
    s = exact(c.witness)
    # the certificate, re-checked: at the boundary, t < T, the flow points out of fvy <= V
    assert s["fvy"] == s["V"] and s["t"] < s["T"] and s["fay"] > 0
    archive, _ = read_archive(PLANTED / "complete2d_accel_timelock.kyx")
    pre = archive.entries[0].expanded_problem().left
    init = {k: v for k, v in s.items() if k not in ("fax", "fay", "la", "r", "t")}
    assert all(k in s for k in ("la", "r"))
    # the initial state part (the controller only sets la, r, fax, fay, t) satisfies Pre
    assert eval_formula(pre, {**init, "t": s["t"]})


def test_time_lock_reached_only_after_an_ode_segment_is_certified():
    """The follower starts at rest: fvy = V is reached only by evolving.  The search follows an
    exact run (the leader standing, the ODE until fvy = V) and certifies the lock there."""
    r = checks_of(PLANTED / "complete2d_accel_timelock_from_rest.kyx")
    [c] = r.time_locks
    assert c.subject.startswith("fvy <= V blocks at fvy = V")
    assert "after 1 decision(s) and ODE segment(s) re-run exactly" in c.detail
    s = exact(c.witness)
    assert s["fvy"] == s["V"] and s["fay"] > 0 and s["t"] < s["T"]


def test_polynomial_flow_and_crossings():
    from dl.vacuity import deeper
    ode = parse_formula("[{x' = v, v' = a, t' = 1}]true").program
    flow = deeper.polynomial_flow(ode, {"x": Fraction(0), "v": Fraction(1), "a": Fraction(-2),
                                        "t": Fraction(0)})
    assert flow is not None
    # x(τ) = τ - τ², v(τ) = 1 - 2τ
    assert deeper._coefficients(flow["x"]) == [0, 1, -1]
    assert deeper.first_crossing([Fraction(1), Fraction(-2)]) == Fraction(1, 2)
    assert deeper.first_crossing([Fraction(0), Fraction(1), Fraction(-1)]) == 1
    assert deeper.first_crossing([Fraction(2), Fraction(0), Fraction(-1)]) == "unknown"  # √2
    assert deeper.first_crossing([Fraction(1), Fraction(-2), Fraction(1)]) is None       # touch
    # not polynomial: x' = x
    assert deeper.polynomial_flow(parse_formula("[{x' = x}]true").program,
                                  {"x": Fraction(1)}) is None


def test_the_real_model_with_the_hold_rule_has_no_time_lock():
    r = checks_of(ROOT / "models" / "complete2d_accel.kyx")
    assert not r.vacuous and not r.time_locks
    assert [c.status for c in r.checks if c.kind == "time-lock"] == ["none found"]


def test_domain_false_after_one_branch_is_a_time_lock_not_vacuity():
    r = checks_of(PLANTED / "domain_false_after_a_branch.kyx")
    assert not r.vacuous
    [c] = r.time_locks
    assert "false right after the controller" in c.subject
    s = exact(c.witness)
    assert s["v"] == 2 and s["t"] < s["T"]


def test_equation_atom_that_the_flow_leaves_is_a_time_lock():
    [c] = checks_of(PLANTED / "equation_domain.kyx").time_locks
    assert c.subject == "y = 0 blocks at y = 0 with y' = 1 ≠ 0"


def test_braking_car_is_a_time_lock_marked_as_saturation():
    [c] = checks_of(PLANTED / "braking_car.kyx").time_locks
    assert c.subject == "v >= 0 blocks at v = 0 with v' = -1 < 0" and c.marked
    [c] = checks_of(PLANTED / "braking_car_unmarked.kyx").time_locks
    assert not c.marked
    [c] = checks_of(PLANTED / "marked_elsewhere.kyx").time_locks
    assert not c.marked                  # a mark on t <= T does not silence v >= 0


# ── the planted models through the gate ──

@pytest.mark.parametrize("name", ["unsat_precondition", "domain_false_at_start",
                                  "controller_deadlock", "defined_unsat_precondition"])
def test_gate_fails_a_vacuous_entry_unless_allowed(name, capsys):
    path = str(PLANTED / f"{name}.kyx")
    assert gate(path) == 1
    out = capsys.readouterr()
    assert "PROVED (vacuous: " in out.out and "vacuous" in out.err
    assert gate(path, "--allow-vacuous") == 0
    assert gate(path, "--vacuity", "off") == 0


@pytest.mark.parametrize("name", ["braking_car_unmarked", "marked_elsewhere",
                                  "domain_false_after_a_branch", "equation_domain"])
def test_gate_warns_on_a_time_lock_and_fails_under_strict(name, capsys):
    path = str(PLANTED / f"{name}.kyx")
    assert gate(path) == 0
    assert "warning: time-lock: " in capsys.readouterr().out
    assert gate(path, "--strict") == 1


def test_strict_passes_a_time_lock_marked_saturation(capsys):
    assert gate(str(PLANTED / "braking_car.kyx"), "--strict") == 0
    assert "(marked @saturation)" in capsys.readouterr().out


def test_gate_on_the_time_locked_follower(capsys):
    """Proved by the model's own proof script (302 obligations): a warning, exit 1 only
    under --strict."""
    path = str(PLANTED / "complete2d_accel_timelock.kyx")
    assert gate(path, "--strict") == 1
    out = capsys.readouterr().out
    assert "=> PROVED: 302/302" in out
    assert "warning: time-lock: fvy <= V blocks at fvy = V with fvy' = " in out


def test_json_and_junit_carry_the_checks(tmp_path, report_validator):
    out, xml = tmp_path / "r.json", tmp_path / "r.xml"
    assert gate(str(PLANTED / "controller_deadlock.kyx"), "--json", str(out),
                "--junit", str(xml)) == 1
    doc = report_validator(json.loads(out.read_text()))
    v = doc["entries"][0]["vacuity"]
    assert doc["entries"][0]["status"] == "proved"          # the statement stays proved
    assert v["vacuous"] is True and v["effort"] == "quick"
    assert {"check": "controller", "status": "vacuous"}.items() <= \
        [c for c in v["checks"] if c["check"] == "controller"][0].items()
    text = xml.read_text()
    assert '<property name="vacuity" value="vacuous"/>' in text
    assert 'name="vacuity.' in text
    # a merged report keeps the finding, and so fails the same way
    from dl import gate as gate_module
    [fr] = gate_module.results_from_json(doc)
    assert gate_failures(fr.entries[0].vacuity)


def test_report_round_trips_through_json():
    r = checks_of(PLANTED / "braking_car.kyx")
    again = VacuityReport.from_json(json.loads(json.dumps(r.as_json())))
    assert [c.as_json() for c in again.checks] == [c.as_json() for c in r.checks]
    assert gate_failures(again, strict=True) == []
    assert gate_failures(checks_of(PLANTED / "braking_car_unmarked.kyx"), strict=True)


# ── the project's own models are not flagged ──

MODELS = sorted((ROOT / "models").glob("*.kyx"))


@pytest.mark.parametrize("path", MODELS, ids=[p.stem for p in MODELS])
def test_own_models_are_not_vacuous_nor_time_locked(path):
    archive, _ = read_archive(path)
    for i in range(len(archive.entries)):
        r = checks_of(path, i)
        assert not r.vacuous, r.checks
        assert not r.time_locks, r.checks
        # "not shown" only where z3 finds no model of the precondition within its budget
        # (complete2d_held): never a witness or a vacuity claim that is not there
        assert all("unknown" in c.detail or "resource limit" in c.detail
                   for c in by_status(r, "not shown")), r.checks


def test_loop_head_reads_the_invariant_of_the_proof():
    """With the proof's session the loop head is checked against the invariant it used."""
    from dl.verify import verify_file
    saved = vacuity.settings.effort
    vacuity.settings.effort = "quick"
    try:
        res = verify_file(ROOT / "models" / "simple2.kyx")
    finally:
        vacuity.settings.effort = saved
    [e] = res.entries
    heads = [c for c in e.vacuity.checks if c.kind == "loop-head"]
    assert heads and all(c.status == "witness" and "invariant" in c.subject for c in heads)


def test_checks_are_off_by_default_in_the_library():
    from dl.verify import verify_file
    assert vacuity.settings.effort == "off"
    [e] = verify_file(ROOT / "models" / "simple1.kyx").entries
    assert e.vacuity is None and "vacuity" not in e.as_json()


def test_a_worker_started_afresh_checks_with_the_commands_effort():
    """The effort reaches a worker process that is not forked (``spawn``, a subprocess)."""
    import os
    import subprocess
    import sys
    with vacuity.chosen("full"):
        out = subprocess.run([sys.executable, "-c", "import dl.vacuity as v; print(v.settings.effort)"],
                             capture_output=True, text=True, cwd=ROOT,
                             env={**os.environ, "PYTHONPATH": str(ROOT)}).stdout.strip()
        assert vacuity.settings.effort == "full"
    assert out == "full"
    assert vacuity.settings.effort == "off" and vacuity.ENVIRONMENT not in os.environ


def test_checks_are_deterministic():
    a = checks_of(PLANTED / "complete2d_accel_timelock.kyx")
    b = checks_of(PLANTED / "complete2d_accel_timelock.kyx")
    assert [c.as_json() for c in a.checks] == [c.as_json() for c in b.checks]


# ── what the machinery must refuse ──

def _problem(text: str):
    return parse_archive(f'ArchiveEntry "x"\nProblem\n{text}\nEnd.\nEnd.\n').entries[0] \
        .expanded_problem()


def test_an_irrational_only_precondition_is_not_shown_never_vacuous():
    """x^2 = 2 has no rational witness: z3's model is algebraic and pinning it to a rational
    fails; no kernel proof of ¬Pre exists either."""
    r = run_checks(_problem("x^2 = 2 -> [x := x;] x^2 = 2"))
    [c] = [c for c in r.checks if c.kind == "precondition"]
    assert c.status == "not shown"
    assert not r.vacuous


def test_an_atom_with_zero_derivative_at_its_boundary_gives_no_certificate():
    """At v = 1 with a := 0 the flow neither leaves nor enters v <= 1: the first-order
    argument says nothing, so no time-lock is reported."""
    r = run_checks(_problem(
        "T > 0 & v = 1 -> [{a := 0; t := 0; {x' = v, v' = a, t' = 1 & t <= T & v <= 1}}*] "
        "v <= 1"))
    assert not r.time_locks
    assert [c.status for c in r.checks if c.kind == "time-lock"] == ["none found"]


def test_a_strict_atom_cannot_block_where_the_domain_holds():
    r = run_checks(_problem(
        "T > 0 & v = 0 -> [{a := 1; t := 0; {v' = a, t' = 1 & t <= T & v < 1}}*] v < 1"))
    assert not r.time_locks


def test_an_environment_atom_is_not_the_systems_time_lock():
    """The leader's own choice (la := *) may stop it at lv = V: not a time-lock of the
    system (LIVENESS.md: the environment's choices may block)."""
    r = run_checks(_problem(
        "T > 0 & V > 0 & 0 <= lv & lv <= V -> [{la := *; ?-1 <= la & la <= 1; t := 0; "
        "{lx' = lv, lv' = la, t' = 1 & t <= T & lv <= V}}*] lv <= V"))
    assert not r.time_locks
    [c] = [c for c in r.checks if c.kind == "time-lock"]
    assert c.status == "not applicable" and "environment" in c.detail


def test_a_blocking_atom_needs_every_other_atom_strictly_inside():
    """At v = 0 = w both atoms are at their boundary: which one blocks is not certain from
    first-order reasoning alone when another atom could block too; no certificate unless some
    state has the others strictly inside (here none: w = v always)."""
    r = run_checks(_problem(
        "T > 0 & v = 0 & w = 0 -> [{a := -1; t := 0; {v' = a, w' = a, t' = 1 & t <= T & "
        "v >= 0 & w >= 0}}*] v >= 0"))
    assert not r.time_locks


def test_kernel_proves_decides_like_the_verdict_step():
    assert kernel_proves(parse_formula("!(x > 0 & x < 0)"), 10.0)
    assert not kernel_proves(parse_formula("!(x > 0)"), 10.0)


def test_non_blocking_reports_a_certified_time_lock_without_asking_a_prover():
    r = checks_of(PLANTED / "equation_domain.kyx", effort="full")
    [c] = [c for c in r.checks if c.kind == "non-blocking"]
    assert c.status == "time-lock" and c.detail.startswith("time-lock found (certified): y = 0")
    assert len(r.time_locks) == 1


def test_a_check_that_breaks_down_never_takes_the_run_with_it(monkeypatch):
    from dl.vacuity import checks
    from dl.verify import verify_file

    def broken(*args, **kw):
        raise RecursionError("deep")
    monkeypatch.setattr(checks, "run_checks", broken)
    monkeypatch.setattr(vacuity.settings, "effort", "quick")
    [e] = verify_file(ROOT / "models" / "simple1.kyx").entries
    assert e.status == "proved"
    [c] = e.vacuity.checks
    assert c.status == "not shown" and "stopped" in c.detail and not e.vacuity.vacuous


def test_the_non_blocking_check_is_guarded():
    """--vacuity full asks dl.vacuity.nonblocking when it is there; when it is not, the check
    says so and proves nothing."""
    r = checks_of(ROOT / "models" / "simple1.kyx", effort="full")
    [c] = [c for c in r.checks if c.kind == "non-blocking"]
    try:
        import dl.vacuity.nonblocking  # noqa: F401
    except ImportError:
        assert (c.status, c.detail) == ("not shown", "not available")
    else:
        assert c.status in ("proved", "not shown")


# ── the annotation ──

def _archive(problem: str):
    return parse_archive(f'ArchiveEntry "x"\nProgramVariables Real x, v, t, T; End.\n'
                         f'Problem\n{problem}\nEnd.\nEnd.\n', "m.kyx")


def test_saturation_marks_are_read_aside_from_the_program():
    marked = _archive("v >= 0 -> [{x' = v, t' = 1 & t <= T & v >= 0} @saturation(v >= 0)] "
                      "v >= 0").entries[0]
    plain = _archive("v >= 0 -> [{x' = v, t' = 1 & t <= T & v >= 0}] v >= 0").entries[0]
    assert marked.saturations == (parse_formula("v >= 0"),)
    assert marked.expanded_problem() == plain.expanded_problem()     # no part of the meaning


def test_saturation_must_name_an_atom_of_the_domain():
    a = _archive("v >= 0 -> [{x' = v & v >= 0} @saturation(v > 0)] v >= 0")
    assert "not an atom of the ODE's domain" in a.entries[0].error
    assert a.entries[0].error.startswith("m.kyx:")
    a = _archive("v >= 0 -> [{x := 1;}* @saturation(v >= 0)] v >= 0")
    assert "@saturation must follow an ODE" in a.entries[0].error


# ── the plot ──

def test_zero_length_intervals_are_found_in_a_trace():
    from dl.sim.plot import zero_length_times
    from dl.sim.simulate import Trace
    tr = Trace(choices=[{"kind": "init", "state": {}}, {"kind": "ode", "duration": 0.5},
                        {"kind": "ode", "duration": 0.0}, {"kind": "ode", "duration": 0.25},
                        {"kind": "ode", "duration": 1e-12}])
    assert zero_length_times(tr) == [0.5, 0.75]


def test_the_chain_is_not_vacuous(tmp_path, report_validator):
    from dl.cli import main
    out = tmp_path / "chain.json"
    assert main(["chain", "1", "--json", str(out), "--quiet", "--no-cache"]) == 0
    [e] = report_validator(json.loads(out.read_text()))["entries"]
    v = e["vacuity"]
    assert v["vacuous"] is False and v["time_lock"] is False
    assert {c["check"] for c in v["checks"] if c["status"] == "witness"} >= \
        {"precondition", "loop-head", "domain", "controller"}


def test_explain_shows_the_vacuity_section_with_its_witnesses(tmp_path, capsys):
    from dl.cli import main
    out = tmp_path / "e.txt"
    assert main(["explain", str(PLANTED / "braking_car.kyx"), "-o", str(out)]) == 0
    text = out.read_text()
    assert "Vacuity: does the proof say something about the system's runs?" in text
    assert "time-lock: time-lock (@saturation)" in text
    assert "v >= 0 blocks at v = 0 with v' = -1 < 0" in text
    assert "Witness: B=" in text
    assert vacuity.settings.effort == "off"          # restored after the command
