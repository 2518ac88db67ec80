"""KeYmaera X's stability tactics (stabilityCLF, stabilityStateMLF) over our kernel: true
switched systems with good Lyapunov functions are proved, and every bad certificate or false
claim is refused by the kernel (the tactic fails, nothing is proved).  Our own examples,
written after KeYmaera X's specification shape; none is taken from its archives."""
import pytest

from dl.parse import parse_formula
from dl.tactics.bellerophon import run_tactic
from dl.tactics.bellerophon import tactics_stability
from dl.tactics.core import ProofSession, TacticFailed

pytestmark = pytest.mark.usefixtures("shared_answers")


def spec(xs: list[str], program: str, norm: str | None = None) -> str:
    """∀ε (ε>0 → ∃δ (δ>0 ∧ ∀x (|x|²<δ² → [program] |x|²<ε²)))."""
    norm = norm or "+".join(f"{x}^2" for x in xs)
    alls = " ".join(f"\\forall {x}" for x in xs)
    return (f"\\forall eps (eps>0 -> \\exists del (del>0 & {alls} "
            f"({norm} < del^2 -> [{program}] {norm} < eps^2)))")


def _run(problem: str, tactic: str) -> ProofSession:
    s = ProofSession(parse_formula(problem))
    left = run_tactic(s, s.goals()[0], tactic)
    assert left == [] and s.proved, (left, s.proved)
    return s


def _refused(problem: str, tactic: str, why: str) -> None:
    s = ProofSession(parse_formula(problem))
    with pytest.raises(TacticFailed) as exc:
        run_tactic(s, s.goals()[0], tactic)
    assert why in str(exc.value), str(exc.value)
    assert not s.proved


# 1D, two modes, common V
ONE_D = "{{x'=-x} ++ {x'=-2*x}}*"
# 1D, state-dependent switching at the origin: V1, V2 meet there (both 0)
ONE_D_STATE = "{{x'=-x & x>=0} ++ {x'=-3*x & x<=0}}*"
# 2D, two stable modes sharing V = x^2+y^2
TWO_D = "{{x'=-x+y, y'=-x-y} ++ {x'=-2*x, y'=-y}}*"
# 2D, state-dependent: mode 1 (x>=0) decreases 2x²+y², mode 2 (x<=0) decreases x²+y²;
# both are y² on the switching line x=0
TWO_D_STATE = "{{x'=-x+y, y'=-2*x-y & x>=0} ++ {x'=-x+y, y'=-x-y & x<=0}}*"
# the same modes switched by a mode variable m, only on the line x=0
TWO_D_GUARDED = ("{m:=0; ++ m:=1;} {{?m=0; {?x=0; m:=1; ++ m:=m;} ++ ?m=1; {?x=0; m:=0; ++ m:=m;}} "
                 "{?m=0; {x'=-x+y, y'=-2*x-y} ++ ?m=1; {x'=-x+y, y'=-x-y}}}*")


@pytest.mark.parametrize("xs, program, tactic", [
    (["x"], ONE_D, 'stabilityCLF("x^2", 1)'),
    (["x"], ONE_D, 'stabilityCLF("3*x^2")'),
    (["x"], ONE_D_STATE, 'stabilityStateMLF("x^2::2*x^2::nil", 1)'),
    (["x", "y"], TWO_D, 'stabilityCLF("x^2+y^2", 1)'),
    (["x", "y"], TWO_D_STATE, 'stabilityStateMLF("2*x^2+y^2::x^2+y^2::nil", 1)'),
    (["x", "y"], TWO_D_GUARDED, 'stabilityStateMLF("2*x^2+y^2::x^2+y^2::nil", 1)'),
    # a centre: V constant along the flow, still Lyapunov stable
    (["x", "y"], "{{x'=y, y'=-x}}*", 'stabilityCLF("x^2+y^2", 1)'),
])
def test_stable_switched_systems_are_proved(xs, program, tactic):
    _run(spec(xs, program), tactic)


def test_the_position_locator_and_a_constant_context():
    # a parameter a>0 outside the specification reaches the mode's dI step (Γc)
    problem = "a>0 -> " + spec(["x"], "{{x'=-a*x} ++ {x'=-2*a*x}}*")
    s = ProofSession(parse_formula(problem))
    left = run_tactic(s, s.goals()[0], "implyR(1); stabilityCLF(\"x^2\", 'R)")
    assert left == [] and s.proved


def test_a_lyapunov_function_that_grows_along_one_mode():
    # x'=x is unstable: the claim is false, and V=x^2 is no invariant of that mode
    _refused(spec(["x"], "{{x'=-x} ++ {x'=x}}*"), 'stabilityCLF("x^2", 1)',
             "no differential invariant")


def test_an_unstable_system_with_a_plausible_v():
    # a saddle: x²+y² looks like a Lyapunov function, but grows along y
    _refused(spec(["x", "y"], "{{x'=-x, y'=y}}*"), 'stabilityCLF("x^2+y^2", 1)',
             "no differential invariant")


@pytest.mark.parametrize("v, why", [
    ("x^2-y^2", "not positive definite"),
    ("x^2", "not positive definite"),          # semi-definite: zero on the whole y axis
    ("x^2+y^4", "not a quadratic form"),
    ("x^2+y^2+z^2", "mentions"),
])
def test_lyapunov_functions_that_are_no_quadratic_forms(v, why):
    _refused(spec(["x", "y"], TWO_D), f'stabilityCLF("{v}", 1)', why)


def test_multiple_lyapunov_functions_that_disagree_on_the_switching_line():
    # each mode decreases its own V (2x²+y² resp. x²+2y²), but on x=0 they are y² and 2y²:
    # leaving mode 2 at x=0 with x²+2y² < c does not bound 2x²+y² by c
    program = "{{x'=-x/10+y, y'=-2*x-y/10 & x>=0} ++ {x'=-x/10+2*y, y'=-x-y/10 & x<=0}}*"
    _refused(spec(["x", "y"], program), 'stabilityStateMLF("2*x^2+y^2::x^2+2*y^2::nil", 1)',
             "after mode")


def test_a_guard_off_the_line_where_the_functions_agree():
    # switching from mode 2 to mode 1 anywhere (no test) needs 2x²+y² ≤ x²+y²: false off x=0
    program = ("{m:=0; ++ m:=1;} {{?m=0; {?x=0; m:=1; ++ m:=m;} ++ ?m=1; {m:=0; ++ m:=m;}} "
               "{?m=0; {x'=-x+y, y'=-2*x-y} ++ ?m=1; {x'=-x+y, y'=-x-y}}}*")
    _refused(spec(["x", "y"], program), 'stabilityStateMLF("2*x^2+y^2::x^2+y^2::nil", 1)',
             "mode 1")


def test_a_guard_that_only_switches_downhill_is_free():
    # switching from mode 1 to mode 2 anywhere is fine: x²+y² ≤ 2x²+y² everywhere
    program = ("{m:=0; ++ m:=1;} {{?m=0; {m:=1; ++ m:=m;} ++ ?m=1; {?x=0; m:=0; ++ m:=m;}} "
               "{?m=0; {x'=-x+y, y'=-2*x-y} ++ ?m=1; {x'=-x+y, y'=-x-y}}}*")
    _run(spec(["x", "y"], program), 'stabilityStateMLF("2*x^2+y^2::x^2+y^2::nil", 1)')


def test_one_lyapunov_function_per_mode():
    _refused(spec(["x", "y"], TWO_D_STATE), 'stabilityStateMLF("x^2+y^2::nil", 1)',
             "one for each mode")


@pytest.mark.parametrize("problem", [
    # ∀δ in place of ∃δ, a post other than |x|²<ε², a norm of other variables
    "\\forall eps (eps>0 -> \\forall del (del>0 -> \\forall x (x^2 < del^2 -> [{x'=-x}*] x^2 < eps^2)))",
    "\\forall eps (eps>0 -> \\exists del (del>0 & \\forall x (x^2 < del^2 -> [{x'=-x}*] x^2 < eps)))",
    "\\forall eps (eps>0 -> \\exists del (del>0 & \\forall x (x^2 < del^2 -> [{x'=-x}*] y^2 < eps^2)))",
    "\\forall eps (eps>0 -> \\exists del (del>0 & \\forall x (x^2 < del^2 -> [{x'=-x}] x^2 < eps^2)))",
])
def test_other_shapes_are_refused(problem):
    s = ProofSession(parse_formula(problem))
    with pytest.raises(TacticFailed):
        run_tactic(s, s.goals()[0], 'stabilityCLF("x^2", 1)')
    assert not s.proved


def test_a_wrong_delta_is_caught_by_the_kernel(monkeypatch):
    # V = x²+100y² needs δ ≤ ε/10; forcing δ = ε must leave the loop's start unproved
    monkeypatch.setattr(tactics_stability, "_ratio", lambda a, b: tactics_stability.Fraction(1))
    _refused(spec(["x", "y"], "{{x'=-x, y'=-y}}*"), 'stabilityCLF("x^2+100*y^2", 1)',
             "the loop invariant at the start")


def test_a_wrong_lower_bound_is_caught_by_the_kernel(monkeypatch):
    # a level above what V bounds (a = 10 for x²+y²): V < 10ε² does not give |x|² < ε²
    real = tactics_stability._quadratic_bounds
    monkeypatch.setattr(tactics_stability, "_quadratic_bounds",
                        lambda v, xs: (tactics_stability.Fraction(10), real(v, xs)[1] * 10))
    _refused(spec(["x", "y"], TWO_D), 'stabilityCLF("x^2+y^2", 1)', "after mode")


# ───────────────────────── attractivity: ∀ε ∀δ ∃T, a clock t ─────────────────────────

def attr_spec(xs: list[str], program: str, clock: str = "t") -> str:
    """∀ε (ε>0 → ∀δ (δ>0 → ∃T (T≥0 ∧ ∀x (|x|²<δ² → [t:=0; program](t≥T → |x|²<ε²)))))."""
    norm = "+".join(f"{x}^2" for x in xs)
    alls = " ".join(f"\\forall {x}" for x in xs)
    return (f"\\forall eps (eps>0 -> \\forall del (del>0 -> \\exists T (T>=0 & {alls} "
            f"({norm} < del^2 -> [{clock}:=0; {program}]({clock}>=T -> {norm} < eps^2)))))")


CLOCKED_TWO_D_STATE = ("{{t'=1, x'=-x+y, y'=-2*x-y & x>=0} ++ "
                       "{t'=1, x'=-x+y, y'=-x-y & x<=0}}*")
CLOCKED_GUARDED = ("{m:=0; ++ m:=1;} {{?m=0; {?x=0; m:=1; ++ m:=m;} ++ ?m=1; {?x=0; m:=0; ++ m:=m;}} "
                   "{?m=0; {t'=1, x'=-x+y, y'=-2*x-y} ++ ?m=1; {t'=1, x'=-x+y, y'=-x-y}}}*")


@pytest.mark.parametrize("xs, program, tactic", [
    (["x"], "{{t'=1, x'=-x} ++ {t'=1, x'=-2*x}}*", 'attractivityCLF("x^2", 1)'),
    (["x", "y"], "{{t'=1, x'=-x+y, y'=-x-y} ++ {t'=1, x'=-2*x, y'=-y}}*",
     'attractivityCLF("x^2+y^2", 1)'),
    (["x", "y"], CLOCKED_TWO_D_STATE, 'attractivityStateMLF("2*x^2+y^2::x^2+y^2::nil", 1)'),
    (["x", "y"], CLOCKED_GUARDED, 'attractivityStateMLF("2*x^2+y^2::x^2+y^2::nil", 1)'),
])
def test_attractive_switched_systems_are_proved(xs, program, tactic):
    _run(attr_spec(xs, program), tactic)


def test_a_decrease_only_on_the_domain():
    # along x'=-x, y'=x+y, -(V)' = 2x²-2xy-2y² is negative at x=0, but at least x²/2 on the
    # cone x >= 2|y| that is the mode's domain: the rate is sampled there, and z3 checks it
    program = "{{t'=1, x'=-x, y'=x+y & x>=2*y & x>=-2*y} ++ {t'=1, x'=-x, y'=-y}}*"
    _run(attr_spec(["x", "y"], program), 'attractivityCLF("x^2+y^2", 1)')


def test_a_centre_is_stable_but_not_attractive():
    # V = x²+y² is constant along the rotation: stability holds (proved above), attractivity
    # is false, and there is no decrease rate
    _refused(attr_spec(["x", "y"], "{{t'=1, x'=y, y'=-x}}*"), 'attractivityCLF("x^2+y^2", 1)',
             "no decrease rate")


def test_attractivity_of_an_unstable_mode():
    _refused(attr_spec(["x"], "{{t'=1, x'=-x} ++ {t'=1, x'=x/10}}*"),
             'attractivityCLF("x^2", 1)', "no decrease rate")


def test_attractivity_needs_the_clock():
    _refused(attr_spec(["x"], "{{t'=1, x'=-x} ++ {x'=-2*x}}*"),
             'attractivityCLF("x^2", 1)', "no clock")


def test_attractivity_with_disagreeing_functions():
    program = ("{{t'=1, x'=-x/10+y, y'=-2*x-y/10 & x>=0} ++ "
               "{t'=1, x'=-x/10+2*y, y'=-x-y/10 & x<=0}}*")
    _refused(attr_spec(["x", "y"], program),
             'attractivityStateMLF("2*x^2+y^2::x^2+2*y^2::nil", 1)', "after mode")


def test_a_wrong_rate_is_caught_by_the_kernel(monkeypatch):
    # claiming V' ≤ −100|x|² (so a T a hundred times too short) for x'=-x, V=x²
    monkeypatch.setattr(tactics_stability, "_rate_bound",
                        lambda v, o, xs, i: tactics_stability.Fraction(100))
    _refused(attr_spec(["x"], "{{t'=1, x'=-x}}*"), 'attractivityCLF("x^2", 1)',
             "does not decrease at the rate")


def test_the_rate_on_a_cone_is_sampled_only_inside_it():
    from dl.parse import parse_program, parse_term
    v = parse_term("x^2+y^2")
    on_cone = parse_program("{t'=1, x'=-x, y'=x+y & x>=2*y & x>=-2*y}")
    everywhere = parse_program("{t'=1, x'=-x, y'=x+y}")
    lam = tactics_stability._rate_bound(v, on_cone, ["x", "y"], 0)
    assert 0 < lam <= tactics_stability.Fraction(1, 2)
    with pytest.raises(TacticFailed, match="no decrease rate"):
        tactics_stability._rate_bound(v, everywhere, ["x", "y"], 0)


def test_names_taken_in_the_context_are_renamed_by_the_kernel():
    # eps and del are free outside: ∀R takes fresh names, the tactic follows them
    problem = "eps=5 & del=0 -> " + spec(["x"], ONE_D)
    s = ProofSession(parse_formula(problem))
    left = run_tactic(s, s.goals()[0], "implyR(1); stabilityCLF(\"x^2\", 1)")
    assert left == [] and s.proved


def test_three_dimensions_and_cross_terms():
    # a damped rotation and a decay sharing x²+y²+z²; uniform decays sharing x²+xy+y²+z²
    program = "{{x'=-x-2*y, y'=2*x-y, z'=-z} ++ {x'=-x, y'=-y, z'=-3*z}}*"
    _run(spec(["x", "y", "z"], program), 'stabilityCLF("x^2+y^2+z^2", 1)')
    program = "{{x'=-x, y'=-y, z'=-z} ++ {x'=-2*x, y'=-2*y, z'=-z}}*"
    _run(spec(["x", "y", "z"], program), 'stabilityCLF("x^2+x*y+y^2+z^2", 1)')
    _run(attr_spec(["x", "y", "z"], "{{t'=1, x'=-x-2*y, y'=2*x-y, z'=-z}}*"),
         'attractivityCLF("x^2+y^2+z^2", 1)')


ARCHIVE = """ArchiveEntry "switched"
ProgramVariables Real x; Real y; End.
Problem {problem} End.
Tactic "t"
  stabilityCLF("{v}", 1)
End.
End.
"""


@pytest.mark.parametrize("v, proved", [("x^2+y^2", True), ("x^2-y^2", False)])
def test_an_archive_entry_by_its_own_stability_tactic(tmp_path, v, proved):
    from dl.verify import verify_file
    path = tmp_path / "switched.kyx"
    path.write_text(ARCHIVE.format(problem=spec(["x", "y"], TWO_D), v=v))
    (r,) = verify_file(path, timeout=5.0, fallback=False).entries
    assert (r.status == "proved") == proved, r.message
    if not proved:          # where and why the tactic stopped
        assert "line 5:3" in r.message and "not positive definite" in r.message, r.message


# ───────────────────────── stabilityTimeMLF: dwell times ─────────────────────────

def timed(grow: str, max_dwell: str, decay: str, min_dwell: str, clock: str = "") -> str:
    """Mode 0 may grow V (for at most max_dwell), mode 1 decays it and must be kept for at
    least min_dwell before going back; the clock t is reset at each switch."""
    guard = "?true" if min_dwell == "0" else f"?t>={min_dwell}"
    return ("{{m:=0; ++ m:=1;} t:=0;} "
            "{{?m=0; {{?true; t:=0;} m:=1; ++ m:=m;} ++ "
            f"?m=1; {{{{{guard}; t:=0;}} m:=0; ++ m:=m;}}}} "
            f"{{?m=0; {{{clock}t'=1, {grow} & t<={max_dwell}}} ++ "
            f"?m=1; {{{clock}t'=1, {decay}}}}}}}*")


def test_a_growing_mode_kept_short_and_a_decaying_mode_kept_long():
    # x'=x/2: (x²)' = x² (rate -1, for at most 1/4); x'=-2x: (x²)' = -4x² (rate 4, at least 1/2)
    _run(spec(["x"], timed("x'=x/2", "1/4", "x'=-2*x", "1/2")),
         'stabilityTimeMLF("x^2::x^2::nil", "(-1)<=0::4>0::nil", 1)')


def test_two_dimensions_with_different_lyapunov_functions_per_mode():
    program = timed("x'=x/10+y, y'=-x+y/10", "1/5", "x'=-x, y'=-2*y", "1")
    _run(spec(["x", "y"], program),
         'stabilityTimeMLF("x^2+y^2::x^2+2*y^2::nil", "(-1/5)<=0::2>0::nil", 1)')


def test_switching_back_at_once_is_unstable():
    # no minimum dwell in the decaying mode: grow, switch, switch back, grow again … the
    # claim is false, and no levels satisfy the dwell conditions
    _refused(spec(["x"], timed("x'=x/2", "1/4", "x'=-2*x", "0")),
             'stabilityTimeMLF("x^2::x^2::nil", "(-1)<=0::4>0::nil", 1)', "dwell times")


def test_a_claimed_rate_faster_than_the_mode():
    # (x²)' = -4x² along x'=-2x: a claimed rate of 8 is caught by dI
    _refused(spec(["x"], timed("x'=x/2", "1/4", "x'=-2*x", "1/2")),
             'stabilityTimeMLF("x^2::x^2::nil", "(-1)<=0::8>0::nil", 1)',
             "no differential invariant")


def test_a_growing_mode_without_a_maximum_dwell_time():
    program = timed("x'=x/2", "1/4", "x'=-2*x", "1/2").replace(" & t<=1/4", "")
    _refused(spec(["x"], program), 'stabilityTimeMLF("x^2::x^2::nil", "(-1)<=0::4>0::nil", 1)',
             "no maximum")


@pytest.mark.parametrize("rates", ['"1>0::nil"', '"x>0::4>0::nil"', '"(-1)>0::4>0::nil"'])
def test_rates_that_are_no_list_of_numbers(rates):
    _refused(spec(["x"], timed("x'=x/2", "1/4", "x'=-2*x", "1/2")),
             f'stabilityTimeMLF("x^2::x^2::nil", {rates}, 1)', "rate")


def test_attractivity_with_dwell_times():
    program = timed("x'=x/2", "1/4", "x'=-2*x", "1/2", clock="c'=1, ")
    _run(attr_spec(["x"], program, clock="c"),
         'attractivityTimeMLF("x^2::x^2::nil", "(-1)<=0::4>0::nil", "1/100", 1)')


@pytest.mark.parametrize("min_dwell, rates, why", [
    ("0", '"(-1)<=0::4>0::nil"', "dwell times"),                  # false: switch back at once
    ("1/2", '"(-1)<=0::8>0::nil"', "does not decrease"),          # a rate faster than x'=-2x
])
def test_attractivity_with_dwell_times_refused(min_dwell, rates, why):
    program = timed("x'=x/2", "1/4", "x'=-2*x", min_dwell, clock="c'=1, ")
    _refused(attr_spec(["x"], program, clock="c"),
             f'attractivityTimeMLF("x^2::x^2::nil", {rates}, 1)', why)


@pytest.mark.parametrize("seed", range(12))
def test_a_common_v_is_accepted_exactly_when_it_does_not_grow(seed):
    # x' = A x with small integer A and V = x²+y²: V' = xᵀ(A+Aᵀ)x ≤ 0 exactly when A+Aᵀ is
    # negative semi-definite; the tactic must prove the claim then and refuse it otherwise
    import random

    import numpy as np
    rng = random.Random(seed)
    a = [[rng.randint(-3, 2) for _ in range(2)] for _ in range(2)]
    ode = f"x'={a[0][0]}*x+{a[0][1]}*y, y'={a[1][0]}*x+{a[1][1]}*y".replace("+-", "-")
    sym = np.array(a) + np.array(a).T
    grows = max(np.linalg.eigvalsh(sym)) > 1e-9
    s = ProofSession(parse_formula(spec(["x", "y"], "{{" + ode + "}}*")))
    try:
        run_tactic(s, s.goals()[0], 'stabilityCLF("x^2+y^2", 1)')
    except TacticFailed:
        pass
    assert s.proved == (not grows), (a, s.proved)
