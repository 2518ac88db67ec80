"""The chain of 2D followers (issue 23; docs/chain.md section 8): `dl chain N --follower 2d`
generates a leader and N differential-drive followers (dl/chain/model2d.py), follower k
tracking the look-ahead point h(k-1) of follower k-1, and proves it link by link with the
complete-2D argument (proofs/chain2d.py).

* the generated model: its decisions never block (the four cases of each choice are
  exhaustive and exclusive, proved), a concrete state satisfies its precondition exactly, and
  a simulated run moves for positive time with both followers turning and following;
* N = 2 is proved through the command, whose JSON and proof sketch are checked; no obligation
  mentions the robots of two links;
* mutants by exact textual replacement of the generated N = 2 model: none is proved, each
  fails in the link its change breaks, at the obligation where it bites.

Which mutants are really unsafe and why (the others break the argument, and are not claimed
unsafe):
  leader-speed-doubled     the leader outruns the box every link assumes of its tracked point.
  leader-approach-doubled  the leader comes back at 2Vb: link 1's braking envelope is too short.
  f2-accel-doubled         follower 2 accelerates h2 at 2Ah after a test made for Ah.
  f2-test-forgets-2eps     follower 2 keeps h2 only minfd+eps below h1: both followers facing
                           each other are then only minfd-eps apart.
  f1-limiter-too-loose     h1 may move up at 2V: it outruns follower 2, whose window is sized
                           for a tracked point moving at V.
"""
from __future__ import annotations

import json
import re
from fractions import Fraction

import pytest

from dl.arith.exact import eval_formula
from dl.chain import model2d
from dl.chain.model2d import Mutant, chain_text
from dl.chain.proof import obligation_robots, robots
from dl.parse import parse_archive
from dl.sim.simulate import simulate
from dl.verify import PROOFS_DIR, load_proof_module, verify_entry, verify_file

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

# the tests that read the N = 2 proof run on one xdist worker (it is made once)
_CHAIN2 = pytest.mark.xdist_group("chain2d-proof")


def entry(n: int, mutant: Mutant | None = None, text: str | None = None):
    return parse_archive(text or chain_text(n, mutant), f"<chain2d {n}>").entries[0]


@pytest.fixture(scope="module")
def proof_module():
    return load_proof_module(PROOFS_DIR / "chain2d.py")


def _link_of(label: str) -> int | None:
    m = re.search(r"link (\d+)", label)
    return int(m.group(1)) if m else None


# ───────────────────────────── the generated model ─────────────────────────────

@pytest.mark.parametrize("n", [1, 2, 5])
def test_the_model_parses_with_one_robot_per_follower(n):
    e = entry(n)
    assert {v for v in e.program_variables if re.fullmatch(r"fdx\d+", v)} == {
        f"fdx{k}" for k in range(1, n + 1)}
    assert robots(e.expanded_problem()) == frozenset(range(n + 1))


def test_the_generator_refuses_what_it_cannot_make():
    with pytest.raises(ValueError, match="number of followers"):
        chain_text(0)
    with pytest.raises(ValueError):
        chain_text(2, Mutant("speed", 2))        # only link 1 has the leader
    with pytest.raises(ValueError):
        chain_text(2, Mutant("chase", 1))        # the intermediate chain's, not this one's


def test_the_choices_never_block(tmp_path):
    """Each guarded choice ``a := *; ?(c1 | c2 | c3 | c4)`` is complete2d.kyx's if-then-else:
    for every state some a passes the test (exhaustive), and no two cases hold at once
    (exclusive) — proved by the kernel, for both axes of a follower of link 1 and of link 2."""
    entries = []
    for k in (1, 2):
        for axis in ("y", "x"):
            guard = re.search(r"\?\((.*)\);\Z", model2d.choice(k, axis), re.S).group(1)
            cases = [c.strip() for c in guard.split("\n        | ")]
            assert len(cases) == 4
            a = model2d.names(k)["ahy" if axis == "y" else "ahx"]
            others = [f"!(({ci}) & ({cj}))" for i, ci in enumerate(cases)
                      for cj in cases[i + 1:]]
            entries.append((f"exhaustive {k}{axis}", f"\\exists {a} ({guard})"))
            entries.append((f"exclusive {k}{axis}", " & ".join(others)))
    text = "".join(f'ArchiveEntry "{name}"\nProblem\n  {p}\nEnd.\nEnd.\n\n' for name, p in entries)
    path = tmp_path / "choices.kyx"
    path.write_text(text, encoding="utf-8")
    results = verify_file(path).entries
    assert [r.status for r in results] == ["proved"] * 8, [(r.name, r.message) for r in results]


# T = V = Ah = 1, Vb = 0, eps = 1/2, minfd = 1: y-window 2*(Gy-2) >= 9, Gx = 4,
# (maxfd-1)^2 = 64 >= 16 + 42.25; the drive as in complete2d's pinned instance
PIN = {"A": 1, "B": 1, "T": 1, "minr": 1, "V": 1, "Vb": 0, "Ah": 1, "eps": Fraction(1, 2),
       "FA": 6, "AW": 8, "Wmax": 3, "Gx": 4, "Gy": Fraction(13, 2), "minfd": 1, "maxfd": 9}
# the leader 10 up driving up at 1; both followers stopped, facing sideways, 5 apart
START = {"lx": 0, "ly": 10, "lv": 1, "ldx": 0, "ldy": 1,
         "fx1": 0, "fy1": 5, "fv1": 0, "w1": 0, "fdx1": 1, "fdy1": 0, "ahx1": 0, "ahy1": 0,
         "fx2": 0, "fy2": 0, "fv2": 0, "w2": 0, "fdx2": 1, "fdy2": 0, "ahx2": 0, "ahy2": 0}
OBSERVATIONS = ("hx1", "hy1", "hvx1", "hvy1", "hx2", "hy2", "hvx2", "hvy2", "la", "t")


def test_initial_condition_is_satisfiable():
    env = {k: Fraction(v) for k, v in {**PIN, **START, "r": 1}.items()}
    env |= {v: Fraction(0) for v in OBSERVATIONS}
    assert eval_formula(entry(2).expanded_problem().left, env) is True


def test_the_followers_turn_and_follow_a_cruising_leader():
    """From the sideways standstill behind a leader cruising up: both followers turn
    (fdy > 0.5), move up, and every link stays in its band."""
    pin = " & ".join(f"{k}={v}" for k, v in {**PIN, **START}.items())
    text = chain_text(2).replace("Problem\n  A>0", f"Problem\n  {pin}\n  & A>0")
    for old, new in [("la := *; ?-B<=la & la<=A;", "la := 0;"),
                     ("r := *; ?r>=minr | r<=-minr;", "r := 1000;")]:
        assert text.count(old) == 1
        text = text.replace(old, new)
    result = simulate(entry(2, text=text), runs=1, steps=20, seed=0, strategy="random")
    (trace,) = result.samples
    assert result.counterexample is None and result.worst_margin >= 0
    assert trace.duration > 2
    end = trace.end_state
    for k in (1, 2):
        assert max(p.state[f"fdy{k}"] for p in trace.points) > 0.5
        assert end[f"fy{k}"] > START[f"fy{k}"] + 0.5
    for p in trace.points:
        s = p.state
        for (ax, ay), (bx, by) in [(("lx", "ly"), ("fx1", "fy1")), (("fx1", "fy1"), ("fx2", "fy2"))]:
            d2 = (s[ax] - s[bx]) ** 2 + (s[ay] - s[by]) ** 2
            assert 1 - 1e-9 <= d2 <= 81 + 1e-9


# ───────────────────────────── the proof, through the command ─────────────────────────────

@pytest.fixture(scope="module")
def chain2(tmp_path_factory):
    """`dl chain 2 --follower 2d` with the model, the JSON report and the proof sketch."""
    from dl.cli import main
    d = tmp_path_factory.mktemp("chain2d")
    paths = {"model": d / "chain2.kyx", "json": d / "r.json", "explain": d / "c.md"}
    code = main(["chain", "2", "--follower", "2d", "-q", "--no-cache", "-o", str(paths["model"]),
                 "--json", str(paths["json"]), "--explain", str(paths["explain"])])
    return code, paths


@_CHAIN2
def test_two_followers_are_proved(chain2, capsys):
    code, paths = chain2
    assert code == 0
    doc = json.loads(paths["json"].read_text())
    (e,) = doc["entries"]
    assert e["status"] == "proved" and e["method"] == "proof script chain2d.py"
    assert len(e["obligations"]) > 400
    assert all(o["status"] == "proved" for o in e["obligations"])
    assert parse_archive(paths["model"].read_text(), "m").entries[0].name.endswith(
        "Chain of 2 differential-drive follower(s)")


@pytest.fixture(scope="module")
def chain2_result(proof_module):
    """The same proof in process (its z3 questions are answered once: conftest.shared_answers)."""
    return verify_entry(entry(2), proof_module.prove, "chain2d")


@_CHAIN2
def test_every_obligation_is_about_one_link(chain2_result):
    """No obligation mentions robots of two links: each is inside link k's {k-1, k}."""
    assert chain2_result.status == "proved"
    links = set()
    for o in chain2_result.obligations:
        rs = obligation_robots(o.formula)
        assert not rs or max(rs) - min(rs) <= 1, (o.label, sorted(rs))
        k = _link_of(o.label)
        links.add(k)
        if k is not None:
            assert rs <= {k - 1, k}, (o.label, sorted(rs))
    assert {1, 2} <= links


@_CHAIN2
def test_a_follower_link_costs_what_the_leader_link_costs(chain2_result):
    """Link 2 (tracking h1) asks as many questions as link 1 (tracking the leader): the same
    argument, with the predecessor's limiter in the place of the leader's speed cap."""
    per_link = {}
    for o in chain2_result.obligations:
        k = _link_of(o.label)
        if k is not None:
            per_link[k] = per_link.get(k, 0) + 1
    assert per_link[1] == per_link[2] > 200


@_CHAIN2
def test_the_proof_sketch_explains_the_2d_chain(chain2):
    text = chain2[1]["explain"].read_text()
    assert "PROVED" in text
    assert "PREDECESSOR LEMMA" in text            # the overview: proofs/chain2d.py's docstring
    assert "cut 2: h1's displacement" in text.replace("\\", "")


@pytest.mark.slow
def test_eight_followers_are_proved(proof_module):
    """`dl chain 8 --follower 2d` (about 30 CPU seconds: bench/chain.md): every link proved,
    each with the same number of questions."""
    result = verify_entry(entry(8), proof_module.prove, "chain2d")
    assert result.status == "proved", result.message
    assert len(result.obligations) == 225 * 8 + 8 + 2
    per_link = {}
    for o in result.obligations:
        per_link[_link_of(o.label)] = per_link.get(_link_of(o.label), 0) + 1
    assert {per_link[k] for k in range(1, 9)} == {per_link[1]}


def test_proofs_chain_proves_a_2d_chain_written_to_models(tmp_path):
    """`dl chain N --follower 2d -o models/chain.kyx`: proofs/chain.py recognises the 2D chain
    and runs proofs/chain2d.py."""
    path = tmp_path / "chain.kyx"
    path.write_text(chain_text(1))
    (result,) = verify_file(path, None, load_proof_module(PROOFS_DIR / "chain.py")).entries
    assert result.status == "proved", result.message


def test_the_command_refuses_bad_followers_and_mutants(capsys):
    from dl.cli import main
    assert main(["chain", "2", "--follower", "3d"]) == 2
    assert "invalid choice: '3d'" in capsys.readouterr().err
    assert main(["chain", "2", "--follower", "2d", "--mutant", "chase:1"]) == 2
    assert "accel:2" in capsys.readouterr().err
    assert main(["chain", "2", "--mutant", "accel:1"]) == 2     # not an intermediate mutant


# ───────────────────────────── mutants: one link breaks ─────────────────────────────

DOMAIN = "& t<=T & 0<=lv & lv<=V & lv*ldy>=-Vb\n"
# (name, old, new, occurrences of old, the link(s) that fail, the first failing label)
MUTANTS = [
    ("leader-speed-doubled", DOMAIN, DOMAIN.replace("lv<=V", "lv<=2*V"), 1, {1},
     "link 1 › cut 2: the leader's displacement"),
    ("leader-approach-doubled", DOMAIN, DOMAIN.replace("-Vb", "-2*Vb"), 1, {1},
     "link 1 › cut 2: the leader's displacement"),
    ("f2-accel-doubled", "ahy2=Ah\n", "ahy2=2*Ah\n", 1, {2},
     "link 2 › y accelerate, x accelerate › y accelerate › Lo falls at most"),
    ("f2-test-forgets-2eps", "2*Ah*(hy1-hy2-(minfd+2*eps)-", "2*Ah*(hy1-hy2-(minfd+eps)-", 4,
     {2}, "link 2 › y hold at vmin"),
    ("f1-limiter-too-loose", "& fv1*fdy1+eps*w1*fdx1<=V\n", "& fv1*fdy1+eps*w1*fdx1<=2*V\n", 1,
     {1, 2}, "link 1 › y"),
    ("f2-centripetal-halved", "fv2'=eps*w2^2+", "fv2'=eps*w2^2/2+", 1, {2},
     "link 2 › cut 3: h'' = (ahx,ahy)"),
    ("box-ignores-2eps", "Gx^2+Gy^2<=(maxfd-2*eps)^2", "Gx^2+Gy^2<=(maxfd-eps)^2", 2, {1, 2},
     "Post › link 1 › Post: |l-h| <= maxfd-2*eps"),
    ("y-window-for-vb-zero", "2*Ah*(Gy-minfd-2*eps)>=(V+Vb+2*Ah*T)^2",
     "2*Ah*(Gy-minfd-2*eps)>=(V+2*Ah*T)^2", 2, {1, 2}, "the design lemma"),
    ("drive-accel-too-weak", "FA*eps>=2*V^2+2*Ah*eps", "FA*eps>=V^2+2*Ah*eps", 2, {1, 2},
     "Post › link 1 › drive: |fa| <= FA"),
    ("turn-rate-too-low", "(eps*Wmax)^2>=2*V^2", "(eps*Wmax)^2>=V^2", 2, {1, 2},
     "Post › link 1 › drive: |w| <= Wmax"),
]
# each mutant re-runs a whole N = 2 proof: the suite keeps one per kind of link (the leader's,
# a follower's); `pytest -m slow` runs them all
IN_SUITE = ("leader-speed-doubled", "f2-accel-doubled")


@pytest.mark.parametrize("name,old,new,count,links,label", [
    pytest.param(*m, id=m[0], marks=() if m[0] in IN_SUITE else pytest.mark.slow)
    for m in MUTANTS])
@_CHAIN2
def test_mutant_is_not_proved(proof_module, name, old, new, count, links, label):
    text = chain_text(2)
    assert text.count(old) == count, f"mutation target {old!r} occurs {text.count(old)} times"
    result = verify_entry(entry(2, text=text.replace(old, new)), proof_module.prove, "chain2d")
    assert result.status == "open", (result.status, result.message)
    failing = [o for o in result.obligations if o.status != "proved"]
    assert failing, result.message
    assert {_link_of(o.label) for o in failing} == links, sorted({o.label for o in failing})[:5]
    assert label in failing[0].label, failing[0].label


def test_the_mutant_option_breaks_one_link():
    assert chain_text(2, Mutant("accel", 2)).count("ahy2=2*Ah\n") == 1
    assert "lv<=2*V" in chain_text(2, Mutant("speed", 1))


def test_enough_mutants():
    assert len(MUTANTS) >= 8
