"""Simulation and falsification (dl/sim): deterministic, every seed fixed."""
from __future__ import annotations

import json
import math
from fractions import Fraction
from pathlib import Path

import pytest

from conftest import DRAWS_PLOTS
from dl.arith.exact import eval_formula
from dl.parse import parse_archive
from dl.sim.certify import certify_trace
from dl.sim.command import build_parser, run
from dl.sim.interval import holds
from dl.sim.simulate import Trace, falsify, replay_trace, simulate, split_problem

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "intermediate.kyx"
FALSE = ROOT / "tests" / "corpus" / "false"
TOL = 1e-6


def entry_of(text: str, name: str = "<string>"):
    return parse_archive(text, name).entries[0]


@pytest.fixture(scope="module")
def source() -> str:
    return MODEL.read_text(encoding="utf-8")


def mutate(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, old
    return text.replace(old, new)


def assert_certified_counterexample(problem, trace: Trace) -> None:
    """The float run violates Post, and its choices re-run exactly (rationals, validated ODE
    enclosures) violate Post on the whole end enclosure: the statement is false."""
    assert trace is not None and trace.violation and trace.exact
    post = split_problem(problem).post
    env = {k: Fraction(v) for k, v in trace.end_state.items()}
    assert eval_formula(post, env) is False      # the float end state, read exactly
    cert = certify_trace(problem, trace)
    assert cert.certified, cert.reason
    assert holds(post, cert.end) is False
    init = {k: Fraction(v) for k, v in cert.initial_state.items()}
    assert eval_formula(split_problem(problem).pre, init) is True


@pytest.mark.parametrize("strategy, runs", [("random", 12), ("adversarial", 4)])
def test_intermediate_model_stays_in_the_band(source, strategy, runs):
    res = simulate(entry_of(source), runs=runs, steps=6, seed=3, strategy=strategy)
    assert res.counterexample is None
    assert res.runs == runs
    assert res.worst_margin >= -TOL, res.worst_margin
    # the follower really stays in minfd <= |l-f| <= maxfd at every recorded state
    for tr in res.samples:
        for p in tr.points:
            s = p.state
            d = math.hypot(s["lx"] - s["fx"], s["ly"] - s["fy"])
            assert s["minfd"] - TOL * (1 + s["minfd"]) <= d <= s["maxfd"] * (1 + TOL) + TOL


UNSAFE_MUTANTS = [
    pytest.param("lv<=(maxfd-minfd)/T & ldy>=0}", "lv<=2*(maxfd-minfd)/T & ldy>=0}",
                 id="leader-speed-bound-doubled"),
    pytest.param("lv<=(maxfd-minfd)/T & ldy>=0}", "lv<=(maxfd-minfd)/T}",
                 id="domain-drops-ldy>=0"),
    pytest.param("fvy := (ly-minfd-fy)/T", "fvy := (ly-fy)/T",
                 id="follower-chases-leader-not-P0"),
    pytest.param("& t<=T &", "& t<=2*T &", id="trigger-bound-2T"),
    pytest.param("fvx := (lx-fx)/T;", "fvx := (lx-fx)/T+1;", id="follower-x-velocity-off-by-1"),
    pytest.param("ldy'=lv*ldx/r", "ldy'=-lv*ldx/r", id="heading-ode-sign-flipped"),
    pytest.param("  & ly-fy>=minfd & (lx-fx)^2+(ly-minfd-fy)^2<=(maxfd-minfd)^2\n  ->",
                 "  & (lx-fx)^2+(ly-minfd-fy)^2<=(maxfd-minfd)^2\n  ->",
                 id="init-drops-ly-fy>=minfd"),
    # the rest of tests/test_mutants_intermediate.py's unsafe mutants
    pytest.param("(lx-fx)^2+(ly-fy)^2<=maxfd^2)", "(lx-fx)^2+(ly-fy)^2<=(maxfd-minfd)^2)",
                 id="post-max-distance-strengthened"),
    pytest.param("minfd>0 & maxfd>minfd\n", "minfd>0 & maxfd>=0\n",
                 id="maxfd>minfd-becomes-maxfd>=0"),
    pytest.param("minfd>0 & maxfd>minfd\n", "maxfd>minfd\n", id="minfd>0-dropped"),
    pytest.param("fx'=fvx,", "fx'=-fvx,", id="follower-x-ode-sign-flipped"),
]


@pytest.mark.parametrize("old, new", UNSAFE_MUTANTS)
def test_unsafe_mutant_is_falsified_with_a_certified_trace(source, old, new):
    entry = entry_of(mutate(source, old, new))
    trace = falsify(entry, runs=15, steps=6, seed=0)
    assert_certified_counterexample(entry, trace)
    assert trace.meta["refined_replay"] is True
    rep = replay_trace(entry, trace)
    assert rep.reproduced and rep.max_deviation == 0.0


def test_leader_speed_mutant_is_found_by_the_adversary(source):
    entry = entry_of(mutate(source, "lv<=(maxfd-minfd)/T & ldy>=0}",
                            "lv<=2*(maxfd-minfd)/T & ldy>=0}"))
    res = simulate(entry, runs=10, steps=6, seed=0, strategy="adversarial")
    assert res.counterexample is not None
    assert res.worst_margin < 0
    assert_certified_counterexample(entry, res.counterexample)


def test_trace_round_trips_through_json_and_replays(source, tmp_path):
    entry = entry_of(mutate(source, "fvy := (ly-minfd-fy)/T", "fvy := (ly-fy)/T"))
    trace = falsify(entry, runs=10, steps=5, seed=1)
    assert trace is not None
    path = tmp_path / "cx.json"
    trace.save(path)
    data = json.loads(path.read_text())
    assert data["format"] == "dl-sim-trace/1" and data["violation"] is True
    back = Trace.load(path)
    assert back.choices == trace.choices
    assert [p.state for p in back.points] == [p.state for p in trace.points]
    rep = replay_trace(entry, back)
    assert rep.reproduced, rep.message
    assert rep.trace.end_state == trace.end_state
    # a replay against the safe model does not reproduce it
    assert not replay_trace(entry_of(source), back).reproduced


def test_replay_detects_a_tampered_trace(source):
    entry = entry_of("""ArchiveEntry "d" ProgramVariables Real x; End.
      Problem x >= 0 -> [{x' = -1}] x >= 0 End. End.""")
    trace = falsify(entry, runs=5, steps=3, seed=0)
    assert trace is not None
    data = trace.to_json()
    data["choices"][-1]["duration"] = 0.0
    rep = replay_trace(entry, Trace.from_json(data))
    assert not rep.reproduced


def test_textbook_false_statement_is_falsified():
    entry = entry_of("""ArchiveEntry "x'=-1" ProgramVariables Real x; End.
      Problem x >= 0 -> [{x' = -1}] x >= 0 End. End.""")
    trace = falsify(entry, runs=5, steps=3, seed=0)
    assert_certified_counterexample(entry, trace)
    assert trace.end_state["x"] < 0


def test_superelastic_bouncing_ball_is_falsified():
    path = FALSE / "bouncing_ball_superelastic.kyx"
    if not path.exists():
        pytest.skip("tests/corpus/false/bouncing_ball_superelastic.kyx is not there")
    entry = entry_of(path.read_text(), str(path))
    trace = falsify(entry, runs=20, steps=6, seed=0)
    s = trace.end_state
    assert trace.violation and trace.exact
    assert s["h"] > s["H"] and s["c"] > 1           # it gained height by bouncing with c > 1
    assert any(c["kind"] == "choice" for c in trace.choices)
    # The float run cannot be certified: the ball lands at t = sqrt(2h/g), irrational for
    # its initial state, and the bounce branch's test ?h = 0 needs h = 0 exactly.
    cert = certify_trace(entry, trace)
    assert not cert.certified and "?h = 0" in cert.reason
    # A rational run exists and is certified: h = 1/2, g = 1 lands at t = 1 with v = -1,
    # c = 2 bounces it to v = 2, and after one more time unit h = 3/2 > H = 1.
    rational = Trace(choices=[
        {"kind": "init", "state": {"H": 1.0, "g": 1.0, "c": 2.0, "h": 0.5, "v": 0.0}},
        {"kind": "loop", "continue": True}, {"kind": "choice", "branch": 1},
        {"kind": "ode", "duration": 1.0},
        {"kind": "loop", "continue": True}, {"kind": "choice", "branch": 0},
        {"kind": "ode", "duration": 1.0}])
    cert = certify_trace(entry, rational)
    assert cert.certified and cert.exact, cert.reason
    # (it stops at the first step where Post is certainly false, before h = 3/2)
    assert cert.end["h"].lo > 1 and cert.end["h"].is_point


def test_valid_textbook_statement_is_not_falsified():
    entry = entry_of("""ArchiveEntry "brake" Definitions Real b; End.
      ProgramVariables Real x, v; End.
      Problem b > 0 & v >= 0 & x + v^2/(2*b) <= 10
        -> [{x' = v, v' = -b & v >= 0}] x <= 10 End. End.""")
    res = simulate(entry, runs=15, steps=3, seed=0, strategy="random")
    assert res.counterexample is None and res.worst_margin >= -TOL


def test_same_seed_same_runs(source):
    a = simulate(entry_of(source), runs=3, steps=3, seed=7)
    b = simulate(entry_of(source), runs=3, steps=3, seed=7)
    assert a.worst_margin == b.worst_margin
    assert [t.choices for t in a.samples] == [t.choices for t in b.samples]


@DRAWS_PLOTS
def test_plot_writes_png(source, tmp_path):
    pytest.importorskip("matplotlib", reason="matplotlib (the plot extra) is not installed")
    from dl.sim.plot import plot_traces
    res = simulate(entry_of(source), runs=2, steps=3, seed=0)
    out = plot_traces(res.samples, tmp_path / "runs.png")
    assert out.stat().st_size > 1000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = plot_traces(res.samples, tmp_path / "runs.svg")
    assert b"<svg" in svg.read_bytes()[:2000]


def test_plot_without_matplotlib_says_how_to_install(monkeypatch, tmp_path):
    import builtins
    from dl.sim import plot

    real_import = builtins.__import__

    def fake_import(name, *args, **kwargs):
        if name == "matplotlib" or name.startswith("matplotlib."):
            raise ImportError("no matplotlib")
        return real_import(name, *args, **kwargs)
    monkeypatch.setattr(builtins, "__import__", fake_import)
    with pytest.raises(plot.PlotUnavailable, match=r"pip install -e '\.\[plot\]'"):
        plot.plot_traces([Trace()], tmp_path / "x.png")


# ───────────────────────────── the command ─────────────────────────────

def cli(*argv) -> int:
    return run(build_parser().parse_args([str(a) for a in argv]))


def test_command_no_violation(capsys, tmp_path):
    code = cli("intermediate", "--runs", 3, "--steps", 3, "--seed", 0)
    out = capsys.readouterr().out
    assert code == 0
    assert "no violation found in 3 runs" in out and "worst margin" in out


def test_command_violation_saves_and_replays_trace(capsys, tmp_path):
    model = tmp_path / "dec.kyx"
    model.write_text("""ArchiveEntry "dec" ProgramVariables Real x; End.
      Problem x >= 0 -> [{x' = -1}] x >= 0 End. End.""")
    trace = tmp_path / "cx.json"
    assert cli(model, "--runs", 5, "--trace", trace) == 1
    out = capsys.readouterr().out
    assert "VIOLATION" in out and str(trace) in out
    assert Trace.load(trace).violation
    assert cli(model, "--replay", trace) == 1
    assert "violation reproduced" in capsys.readouterr().out


def test_command_parse_error_is_file_line_col(capsys, tmp_path):
    bad = tmp_path / "bad.kyx"
    bad.write_text('ArchiveEntry "b"\nProblem x >= 0 -> [x := ] x >= 0 End. End.')
    assert cli(bad) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{bad}:2:") and "Traceback" not in err


def test_command_usage_errors(capsys, tmp_path):
    assert cli(tmp_path / "missing.kyx") == 2
    assert cli("intermediate", "--entry", "no such entry") == 2
    assert cli("intermediate", "--runs", 0) == 2
    bad_trace = tmp_path / "t.json"
    bad_trace.write_text("{}")
    assert cli("intermediate", "--replay", bad_trace) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_command_float_only_violation_is_not_a_violation(capsys, tmp_path):
    # y stays exactly 0 (0.1 is 1/10); the float run blows the rounding error up past 1
    model = tmp_path / "float.kyx"
    model.write_text("""ArchiveEntry "f" ProgramVariables Real x, y; End.
      Problem x = 0.1 & y = 0 -> [{y := 1000*y + x*x - 0.01;}*] y < 1 End. End.""")
    trace = tmp_path / "cx.json"
    assert cli(model, "--runs", 10, "--steps", 8, "--trace", trace) == 3
    out = capsys.readouterr().out
    assert "a simulated run violates the postcondition; not certified" in out
    assert "VIOLATION" not in out
    assert not Trace.load(trace).certified
    assert cli(model, "--replay", trace) == 3
    assert "not certified" in capsys.readouterr().out


def test_the_interpreted_functions_evaluate_as_z3_reads_them():
    """min, max, abs (the reader's interpreted functions; S1's controller uses min) evaluate
    in floating point as z3 and the exact evaluator read them; another function symbol is
    refused by name."""
    from dl.sim.evaluate import Unsupported, compile_term
    from dl.syntax import Apply, Var
    from dl.tactics.script import term
    index = {"x": 0, "y": 1}
    for text, want in [("min(x,y)", -2.0), ("max(x,y)", 3.0), ("abs(x)+abs(y)", 5.0),
                       ("-min(x,2*y)/2", 1.0)]:
        assert compile_term(term(text), index)([-2.0, 3.0]) == want, text
        exact = {"x": Fraction(-2), "y": Fraction(3)}
        assert eval_formula(parse_archive(
            f'ArchiveEntry "e"\nProgramVariables\n Real x, y;\nEnd.\nProblem\n {text}={want}\n'
            "End.\nEnd.\n", "e.kyx").entries[0].expanded_problem(), exact) is True
    with pytest.raises(Unsupported, match="function symbol f"):
        compile_term(Apply("f", (Var("x"),)), index)


def test_the_interpreted_functions_translate_to_z3():
    """The simulator's z3 proposals (initial states, vacuity witnesses) read min, max, abs as
    z3 does (an ite)."""
    import z3
    from dl.sim.evaluate import to_z3_term
    from dl.tactics.script import term
    env = {"x": z3.RealVal(-2), "y": z3.RealVal(3)}
    for text, want in [("min(x,y)", -2), ("max(x,y)", 3), ("abs(x)+abs(y)", 5),
                       ("-min(x,2*y)/2", 1)]:
        assert z3.simplify(to_z3_term(term(text), env) == want), text
