"""The chain of N followers (issue 13): the generated model, its compositional proof, mutants
that break one link, and the ``dl chain`` command."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from conftest import DRAWS_PLOTS, shares_proof, verified
from dl.chain import model
from dl.chain.model import Mutant, chain_text, robot_of
from dl.chain.proof import obligation_robots, prove, robots
from dl.parse import parse_archive, parse_formula
from dl.verify import MODELS_DIR, PROOFS_DIR, load_proof_module, verify_entry, verify_file

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent


def entry(n: int, mutant: Mutant | None = None):
    return parse_archive(chain_text(n, mutant), f"<chain {n}>").entries[0]


def run(n: int, mutant: Mutant | None = None):
    return verify_entry(entry(n, mutant), prove, "chain")


# the tests that read ``chain3`` run on one xdist worker, so the three-follower proof is made
# once (each worker that ran one of them proved it again)
_CHAIN3 = pytest.mark.xdist_group("chain3-proof")


@pytest.fixture(scope="module")
def chain3():
    return run(3)


# the tests that read ``chain1`` run on one xdist worker, with the intermediate model's
# pinned-status run (conftest.verified) that the first of them compares with
_CHAIN1 = shares_proof(MODELS_DIR / "intermediate.kyx")


@pytest.fixture(scope="module")
def chain1():
    return run(1)


def _link_of(label: str) -> int | None:
    m = re.search(r"link (\d+)", label)
    return int(m.group(1)) if m else None


# ───────────────────────────── the generated model ─────────────────────────────

@pytest.mark.parametrize("n", [1, 2, 5, 32])
def test_the_model_parses_with_one_robot_per_follower(n):
    e = entry(n)
    followers = {v for v in e.program_variables if re.fullmatch(r"fx\d+", v)}
    assert followers == {f"fx{k}" for k in range(1, n + 1)}
    assert robots(e.expanded_problem()) == frozenset(range(n + 1))


def test_safety_names_every_adjacent_band_and_every_other_pair():
    post = parse_formula(model.safety(4))
    text = str(post)
    for k in range(1, 5):
        assert str(parse_formula(model.band(k))).split(" & ")[0] in text
    pairs = [(i, j) for i in range(5) for j in range(i + 2, 5)]
    assert len(pairs) == 6
    for i, j in pairs:
        assert str(parse_formula(model.apart(i, j))) in text


def test_one_follower_is_the_intermediate_model_renamed():
    ours = str(entry(1).expanded_problem())
    inter = parse_archive((MODELS_DIR / "intermediate.kyx").read_text(), "i").entries[0]
    assert re.sub(r"\b(fvx|fvy|fx|fy)1\b", r"\1", ours) == str(inter.expanded_problem())


@pytest.mark.parametrize("bad", [0, -1, model.MAX_FOLLOWERS + 1])
def test_the_generator_refuses_a_bad_number_of_followers(bad):
    with pytest.raises(ValueError, match="number of followers"):
        chain_text(bad)


def test_mutants_must_name_a_link_they_can_break():
    with pytest.raises(ValueError):
        chain_text(2, Mutant("speed", 2))        # only link 1 has the leader's speed bound
    with pytest.raises(ValueError):
        chain_text(2, Mutant("chase", 3))
    with pytest.raises(ValueError):
        chain_text(2, Mutant("teleport", 1))


# ───────────────────────────── the proof ─────────────────────────────

@_CHAIN1
def test_one_follower_proves_like_the_intermediate_model(chain1):
    ref = verified(MODELS_DIR / "intermediate.kyx", PROOFS_DIR / "intermediate.py").entries[0]
    assert chain1.status == ref.status == "proved"
    ours = [re.sub(r"\b(fvx|fvy|fx|fy)1\b", r"\1", o.label) for o in chain1.obligations]
    assert ours == [o.label for o in ref.obligations]


@_CHAIN3
def test_three_followers_are_proved(chain3):
    assert chain3.status == "proved", chain3.message
    assert chain3.session.proved


@_CHAIN3
def test_every_obligation_is_about_one_link(chain3):
    """No obligation mentions robots of two links: each is inside some {k-1, k}."""
    for o in chain3.obligations:
        rs = obligation_robots(o.formula)
        assert not rs or max(rs) - min(rs) <= 1, (o.label, sorted(rs))
        k = _link_of(o.label)
        if k is not None and "moves like a leader" not in o.label:
            assert rs <= {k - 1, k}, (o.label, sorted(rs))


def _ode_steps(result):
    """(link, ODE) for every ODE rule applied inside a link's step."""
    from dl.syntax import ODE as _ODE, Box as _Box
    out = []
    for app in result.session.rule_log:
        k = _link_of(app.label)
        if k is None or not app.label.startswith("Step") or app.rule not in (
                "dC", "dI", "dG", "dW", "box_forall", "box_implies_constant"):
            continue
        for f in app.goal.succ:
            if isinstance(f, _Box) and isinstance(f.program, _ODE):
                out.append((k, f.program))
    return out


@_CHAIN3
def test_a_link_carries_only_its_own_robots_motion(chain3):
    """dropODE: link k's ODE steps see robots k-1 and k (and the leader's speed and heading,
    which the domain reads) — the same equations, renamed, for every link k >= 2, so its ODE
    work does not grow with N."""
    steps = _ode_steps(chain3)
    assert {k for k, _ in steps} == {1, 2, 3}
    for k, ode in steps:
        followers = {robot_of(v) for v in ode.variables} - {None, 0}
        assert followers <= {k - 1, k}, (k, ode.variables)
        if k >= 2:
            base = {v for v in ode.variables if v not in ("d1", "d2")}
            assert base == {"lv", "ldx", "ldy", f"fx{k - 1}", f"fy{k - 1}", f"fx{k}",
                            f"fy{k}", "t"}, (k, ode.variables)
    applied = [a for a in chain3.session.rule_log if a.rule == "dropODE"]
    assert applied and all(a.premises[0] != a.goal for a in applied)


@_CHAIN3
def test_the_work_per_link_is_the_same_for_every_follower_link(chain3):
    per_link: dict[int, list[str]] = {}
    for o in chain3.obligations:
        k = _link_of(o.label)
        if k is not None and o.label.startswith("Step"):
            per_link.setdefault(k, []).append(re.sub(r"\d", "#", o.label.split(" › ", 2)[2]))
    assert per_link[2] == per_link[3]
    # link 1 has the leader's heading cut and no predecessor lemma
    assert len(per_link[1]) == len(per_link[2]) - 4 + 2


def test_post_costs_three_solver_calls_for_any_n():
    """Post: one lemma for every link's band, two for all N(N-1)/2 other pairs; each link and
    each pair then takes kernel steps only.  Init: one question per link."""
    result = run_post_only(5)
    post = [o for o in result.obligations if o.label.startswith("Post")]
    init = [o for o in result.obligations if o.label.startswith("Init")]
    assert len(post) == 3 and len(init) == 5
    assert all(o.status == "proved" for o in result.obligations)


def run_post_only(n: int):
    """Only the Init and Post branches (the step is left open): cheap, for counting."""
    from dl.chain import proof as chain_proof
    from dl.tactics.core import ProofSession
    from dl.tactics.script import flatten, loop_invariant
    s = ProofSession(entry(n).expanded_problem())
    g = flatten(s, s.goals()[0])
    init, step, post = loop_invariant(s, g, model.loop_invariant(n))
    chain_proof.prove_init(s, init, n)
    chain_proof.prove_post(s, post, n)
    assert s.goals() == [step]          # everything else is closed

    class R:
        obligations = s.obligations
    return R


# ───────────────────────────── mutants: one link breaks ─────────────────────────────

def _failing(result):
    return [o for o in result.obligations if o.status != "proved"]


def test_a_leader_too_fast_breaks_link_1_only():
    result = run(2, Mutant("speed", 1))
    assert result.status == "open"
    bad = _failing(result)
    assert bad and all(_link_of(o.label) == 1 for o in bad), [o.label for o in bad]
    assert any("cut 7" in o.label for o in bad)
    assert all(_link_of(g.label) == 1 for g in result.session.open_goals())


def test_a_follower_chasing_the_wrong_point_breaks_its_link_only():
    """Follower 1 chases the leader itself: link 1 fails; so does the lemma that robot 1 moves
    like a leader (checked where link 2 uses it) — both are about the robots of link 1 (it may
    run faster than D/T), nothing else fails."""
    result = run(2, Mutant("chase", 1))
    assert result.status == "open"
    bad = _failing(result)
    assert any(_link_of(o.label) == 1 for o in bad)
    for o in bad:
        assert obligation_robots(o.formula) <= {0, 1}, (o.label, o.formula)
        assert _link_of(o.label) == 1 or "f1 moves like a leader" in o.label, o.label


# ───────────────────────────── the command ─────────────────────────────

def test_dl_chain_reports_like_dl_verify(tmp_path, capsys):
    from dl.cli import main
    out = tmp_path / "chain1.kyx"
    report = tmp_path / "r.json"
    code = main(["chain", "1", "-o", str(out), "--json", str(report), "--cache",
                 str(tmp_path / "cache")])
    text = capsys.readouterr().out
    assert code == 0
    assert "=> PROVED: 40/40 obligations proved" in text
    assert "1 entry in 1 file(s): 1 proved" in text
    doc = json.loads(report.read_text())
    assert doc["file"] == str(out)
    assert doc["entries"][0]["status"] == "proved"
    assert len(doc["entries"][0]["obligations"]) == 40
    assert parse_archive(out.read_text(), str(out)).entries[0].name.startswith("Follow the leader")


def test_dl_chain_exit_codes(tmp_path, capsys):
    from dl.cli import main
    assert main(["chain", "0"]) == 2
    assert "number of followers" in capsys.readouterr().err
    assert main(["chain", "2", "--mutant", "chase"]) == 2
    assert main(["chain", "1", "--mutant", "speed:1", "--no-cache", "-q"]) == 1
    text = capsys.readouterr().out
    assert "=> OPEN" in text and "cut 7" in text


def test_a_generated_chain_can_be_simulated(tmp_path, capsys):
    from dl.cli import main
    path = tmp_path / "chain2.kyx"
    path.write_text(chain_text(2))
    assert main(["simulate", str(path), "--runs", "2", "--steps", "2"]) == 0
    assert "no violation found" in capsys.readouterr().out


def test_proofs_chain_runs_the_generated_proof(tmp_path):
    """`dl chain N -o models/chain.kyx` makes `dl verify chain` / `dl explain chain` find
    proofs/chain.py, which proves any generated chain (N read off the model)."""
    from dl.verify import resolve_target
    assert resolve_target("chain")[1] in (None, PROOFS_DIR / "chain.py")
    assert resolve_target(str(MODELS_DIR / "chain.kyx"))[0] == MODELS_DIR / "chain.kyx"
    path = tmp_path / "chain.kyx"
    path.write_text(chain_text(1))
    result = verify_file(path, None, load_proof_module(PROOFS_DIR / "chain.py"))
    assert result.entries[0].status == "proved"
    assert result.entries[0].method == "proof script chain.py"


@DRAWS_PLOTS
def test_a_chain_plot_shows_every_robot_and_every_link(tmp_path):
    pytest.importorskip("matplotlib")
    from dl.chain.command import _plot
    out = tmp_path / "chain2.png"
    assert _plot(str(out), entry(2), 2, quiet=True) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _chain_trace(n: int, moving: bool = True):
    """A made-up run of a chain: robot k at (k, -k) moving up at speed 1 (or standing)."""
    from dl.sim.simulate import Trace, TracePoint
    points = []
    for t in ([0.0, 0.5, 1.0] if moving else [0.0]):
        state = {"minfd": 0.5, "maxfd": 2.0, "lx": 0.0, "ly": t}
        for k in range(1, n + 1):
            state[f"fx{k}"], state[f"fy{k}"] = float(k) * 0.1, -float(k) + t
        points.append(TracePoint(t, "ODE", state))
    return Trace(points=points)


@DRAWS_PLOTS
def test_dl_simulate_plots_a_chain_as_paths_and_bands():
    """dl simulate recognises a chain by its variable names: one path per robot, one band
    line per link (not one panel per variable); the intermediate model's names are not a
    chain."""
    pytest.importorskip("matplotlib")
    from dl.sim import plot as simplot
    assert simplot.chain_robots({"lx", "ly", "fx", "fy"}) == []
    assert [r[2] for r in simplot.chain_robots(_chain_trace(3).points[0].state)] == [
        "leader", "f1", "f2", "f3"]
    plt = simplot._pyplot()
    # the run that moves is drawn in colour, the one that stands still in grey
    fig = simplot._plot_chain(plt, [_chain_trace(3, moving=False), _chain_trace(3)], None,
                              simplot.chain_robots(_chain_trace(3).points[0].state))
    paths, bands = fig.axes
    assert [ln.get_label() for ln in paths.lines if not ln.get_label().startswith("_")] == [
        "leader", "f1", "f2", "f3"]
    links = [ln for ln in bands.lines if ln.get_label().startswith("link")]
    assert [ln.get_label() for ln in links] == ["link 1", "link 2", "link 3"]
    # link 2: robots 1 and 2 are sqrt(0.1^2 + 1) apart, i.e. (d - minfd)/(maxfd - minfd)
    d = (0.1 ** 2 + 1) ** 0.5
    assert list(links[1].get_ydata()) == pytest.approx([(d - 0.5) / 1.5] * 3)
    plt.close(fig)


def test_simulation_samples_prefer_runs_that_move():
    """Many sampled initial states have the leader faster than the domain's bound, so the
    run stands still where it starts; the samples kept for a plot prefer runs that move."""
    from dl.sim.simulate import SimOptions, simulate
    problem = entry(1).expanded_problem()
    every = simulate(problem, runs=5, steps=3, seed=0, options=SimOptions(keep=5)).samples
    # in these 5 runs, one of the first three stands still, and three runs move
    assert any(tr.duration == 0 for tr in every[:3]) and sum(tr.duration > 0 for tr in every) == 3
    kept = simulate(problem, runs=5, steps=3, seed=0, options=SimOptions(keep=3)).samples
    assert len(kept) == 3 and all(tr.duration > 0 for tr in kept)


@_CHAIN1
def test_dl_chain_explain_writes_the_proof_sketch(tmp_path, chain1):
    from dl.chain.command import _write_explanation
    out = tmp_path / "chain1.md"
    assert _write_explanation(str(out), chain1, entry(1)) == 0
    text = out.read_text()
    assert "moves like a leader" in text        # the overview: dl/chain/proof.py's docstring
    assert "cut 7: d2 <= D*t/T" in text.replace("\\", "")
