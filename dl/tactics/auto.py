"""``auto``: the automatic proof strategy, built only from kernel rules.

It decomposes propositional structure and hybrid programs, proves loops with their
``@invariant`` annotations, and proves ODEs with their annotations as a chain of differential
cuts — each cut by a differential invariant, a Darboux argument (cofactor found by sympy's
polynomial division: exact, or for an inequality with a remainder the kernel's premise must
show non-negative), a barrier certificate (strict or not), or the ODE's polynomial solution
(with ``--sos``, last, a barrier certificate found by sums-of-squares programming,
:mod:`dl.tactics.sos`); a cut ``A -> B`` whose premise the ODE cannot change as ``B``
assuming ``A`` — then
differential weakening and real arithmetic.  What it cannot prove it leaves open, with the
obligation that failed and why.  A heuristic here can make auto weaker, never unsound: every
step goes through :mod:`dl.kernel`.
"""
from __future__ import annotations

from dl.arith import sympy_bridge
from dl.semantics import (
    all_vars, bound_vars, free_vars, fresh_name, is_first_order, substitute,
)
from dl.syntax import (
    And, AssignAny, Assign, Box, Choice, Cmp, Compose, Diamond, Dual, Equiv,
    Exists, Forall, Formula, Imply, Loop, Minus, Not, Number, ODE, Or, Test, Var, conj,
)
from dl.tactics.annotations import ode_annotations, resolve_old
from dl.tactics.assumptions import use_modal_assumption
from dl.tactics.core import ProofSession, TacticFailed
from dl.tactics.games import diamond_step, induction
from dl.tactics.questions import ask

MAX_STEPS = 20000


def auto(session: ProofSession, gid: int | None = None) -> None:
    """Prove goal ``gid`` (default: every open goal) as far as possible."""
    session.in_auto += 1           # auto's way of asking questions (dl.tactics.questions)
    try:
        _auto(session, gid)
    finally:
        session.in_auto -= 1


def _auto(session: ProofSession, gid: int | None) -> None:
    work = [gid] if gid is not None else session.goals()
    steps = 0
    while work:
        g = work.pop()
        if not session.is_open(g):
            continue
        steps += 1
        if steps > MAX_STEPS:
            session.leave_open(g, "auto gave up: too many steps")
            continue
        new = _step(session, g)
        work.extend(reversed(new))


def _short(f: Formula, limit: int = 48) -> str:
    text = str(f)
    return text if len(text) <= limit else text[: limit - 1] + "…"


_FLATTEN = {And: "andL", Exists: "existsL", Not: "notL"}


def _step(session: ProofSession, g: int) -> list[int]:
    """One decomposition step on goal g; returns the goals to continue with."""
    seq = session.sequent(g)
    # antecedent: flatten conjunctions and existentials first, the first such formula (the
    # sequent's index lists them by class: the antecedent of a long program holds one
    # equation per assignment, and a scan would cost that much at every step)
    for i in seq.ante_positions(*_FLATTEN)[:1]:
        return session.apply(g, _FLATTEN[type(seq.ante[i])], -(i + 1))
    for i, f in enumerate(seq.succ):
        pos = i + 1
        match f:
            case Imply():
                return session.apply(g, "implyR", pos)
            case Not():
                return session.apply(g, "notR", pos)
            case Or():
                return session.apply(g, "orR", pos)
            case Forall():
                return session.apply(g, "allR", pos)
            case Equiv():
                return session.apply(g, "equivR", pos, labels=["→", "←"])
            case And() if not is_first_order(f):
                return session.apply(g, "andR", pos,
                                     labels=[_short(f.left), _short(f.right)])
            case Box(program=a):
                # assumed as it is (a loop invariant that is a box, a test's [α]P): identity
                for j in seq.ante_positions(Box):
                    if seq.ante[j] == f:
                        return session.apply(g, "close", -(j + 1), pos)
                return _box_step(session, g, pos, f, a)
            case Diamond():
                new = diamond_step(session, g, pos, f)
                if new is not None:
                    return new
                session.leave_open(g, _diamond_open(f))
                return []
    # a box among the assumptions: taken apart so that arithmetic can use it
    new = use_modal_assumption(session, g)
    if new is not None:
        return new
    # only first-order formulas are left that matter: real arithmetic
    ask(session, g)
    return []


def _diamond_open(f: Diamond) -> str:
    if isinstance(f.program, Loop):
        return ("Angel's repetition <a*>P is not proved by auto: it needs a variant that "
                "counts down (game_converge)")
    return "diamond modalities <a>P of this kind are not proved by auto"


def _box_step(session: ProofSession, g: int, pos: int, f: Box, a) -> list[int]:
    match a:
        case Compose():
            return session.apply(g, "composeb", pos)
        case Choice():
            (h,) = session.apply(g, "choiceb", pos)
            return session.apply(h, "andR", pos, labels=["choice left", "choice right"])
        case Test():
            return session.apply(g, "testb", pos)
        case AssignAny():
            return session.apply(g, "randomb", pos)
        case Assign():
            return assign(session, g, pos, f)
        case Loop():
            return _loop(session, g, pos, f)
        case ODE():
            # a modal assumption about what the ODE changes would be lost at the ODE (only
            # the constant context survives): first turn it into a first-order fact
            new = use_modal_assumption(session, g, bound_vars(a))
            if new is not None:
                return new
            return prove_ode(session, g, pos)
        case Dual():
            return session.apply(g, "dualb", pos)
    session.leave_open(g, f"auto cannot handle the program {a}")
    return []


def assign(session: ProofSession, g: int, pos: int, f: Box) -> list[int]:
    """``[x:=e]P`` by substitution where admissible — unless an ``@invariant`` annotation
    inside P mentions x (a ghost such as ``x0 := x`` named in a loop invariant): then as the
    equation ``x = e``, so the annotation keeps talking about the assigned value."""
    if not _binds_first(f) and f.program.name not in annotation_vars(f.body):
        try:
            return session.apply(g, "assignb", pos)
        except TacticFailed:
            pass
    return session.apply(g, "assignb_eq", pos)


def _binds_first(f: Box) -> bool:
    """Would ``assignb`` refuse ``[x:=e][a]Q`` because ``a`` binds ``x``, which ``[a]Q`` reads?
    Exactly the first clash the substitution meets (``[a;b]P`` after composeb, at every
    assignment of a long program), found without building and catching the refusal."""
    x, body = f.program.name, f.body
    return isinstance(body, (Box, Diamond)) and x in free_vars(body) and \
        x in bound_vars(body.program)


def annotation_vars(e) -> set[str]:
    """Variables mentioned in the ``@invariant`` annotations of loops and ODEs inside ``e``."""
    return set(_annotation_vars(e))


# Memo by node identity (annotations take no part in equality, so an equality-keyed cache
# would mix up annotated and unannotated nodes); the node is kept in the entry so that its id
# is not reused.  Each assignment asks about the rest of the program, which is shared with
# the previous step: without the memo a loop body of n assignments costs O(n^2).
_ANNOTATION_MEMO: dict[int, tuple[object, frozenset[str]]] = {}


def _annotation_vars(e) -> frozenset[str]:
    """Bottom-up with an explicit stack, children first (a program of 10^4 statements must
    not reach the recursion limit), each node's answer memoised."""
    if len(_ANNOTATION_MEMO) > 200_000:     # bounded; cleared between questions, never during one
        _ANNOTATION_MEMO.clear()
    stack = [e]
    while stack:
        x = stack[-1]
        if _memo_hit(x) is not None:
            stack.pop()
            continue
        kids = _node_children(x)
        pending = [y for y in kids if _memo_hit(y) is None]
        if pending:
            stack.extend(pending)
            continue
        stack.pop()
        out: set[str] = set()
        if isinstance(x, (Loop, ODE)):
            for h in x.invariants:
                out.update(all_vars(h))
        for y in kids:
            out |= _memo_hit(y)
        _ANNOTATION_MEMO[id(x)] = (x, frozenset(out))
    return _memo_hit(e)


def _memo_hit(x) -> frozenset[str] | None:
    hit = _ANNOTATION_MEMO.get(id(x))
    return hit[1] if hit is not None and hit[0] is x else None


def _node_children(x) -> list:
    """The syntax nodes among ``x``'s fields (inside tuples and pairs too)."""
    kids = []
    for fld in getattr(x, "__dataclass_fields__", {}):
        v = getattr(x, fld)
        for item in (v if isinstance(v, tuple) else (v,)):
            for y in (item if isinstance(item, tuple) else (item,)):
                if hasattr(y, "__dataclass_fields__"):
                    kids.append(y)
    return kids


# ───────────────────────────── loops ─────────────────────────────

def _loop(session: ProofSession, g: int, pos: int, f: Box) -> list[int]:
    loop = f.program
    if loop.invariants and not any(_uninterpreted(i) for i in loop.invariants):
        g, invs = resolve_old(session, g, list(loop.invariants))
        inv = conj(invs)
    else:
        # no annotation, or one about an undefined predicate (a tutorial's blank
        # ``@invariant(J(v))`` for the student to define), which no step can prove
        guess = loop_candidates(session, g, pos)
        if guess is not None:
            try:
                with session.attempt():
                    goals = induction(session.apply, session.sequent, g, pos, guess,
                                      labels=["Init", "Step", "Post"], detail=str(guess))
                    session.sublabel(goals[1], "no @invariant given; generated " + _short(guess))
                    _closes(session, lambda: auto_goals(session, goals))
                return []
            except TacticFailed:
                pass
        inv = f.body   # the best guess without a hint: the postcondition itself
    init, step, post = induction(session.apply, session.sequent, g, pos, inv,
                                 labels=["Init", "Step", "Post"], detail=str(inv))
    if inv is f.body:
        session.sublabel(step, "no @invariant given; tried the postcondition")
    return [init, step, post]


def _uninterpreted(f: Formula) -> bool:
    """Whether ``f`` applies a predicate symbol that has no definition (definitions are
    expanded before a proof, so any predicate application left is one)."""
    from dl.syntax import PredApply
    if isinstance(f, PredApply):
        return True
    return any(_uninterpreted(k) for k in _node_children(f) if isinstance(k, Formula))


#: loop-invariant generation: at most this many facts, and this many pruning rounds
MAX_LOOP_FACTS = 8
MAX_LOOP_ROUNDS = 3
#: z3 seconds per question while guessing (the final proof uses the session's timeout)
GUESS_TIMEOUT = 2.0


def loop_candidates(session: ProofSession, g: int, pos: int) -> Formula | None:
    """A loop invariant where none is annotated (KeYmaera X's candidates: the postcondition,
    the initial conditions the loop preserves, their conjunction), by Houdini-style pruning:
    start from the postcondition's conjuncts and the context facts about variables the loop
    changes; drop every fact that the loop body does not preserve (assuming all the others);
    repeat.  Each check runs ``auto`` in a scratch session — a guess only: the caller proves
    the result through the kernel, and nothing here decides a verdict."""
    from dl.kernel import Sequent
    seq = session.sequent(g)
    f = seq.at(pos)
    changed = bound_vars(f.program)
    facts: list[Formula] = []
    hinted = [c for h in session.hints for c in _conjuncts(h)]   # the tactic's, first
    limit = MAX_LOOP_FACTS + min(len(hinted), MAX_LOOP_FACTS)
    for h in hinted + list(seq.ante) + [f.body]:
        for c in _conjuncts(h):
            if (is_first_order(c) and free_vars(c) & changed and c not in facts
                    and len(facts) < limit):
                facts.append(c)
    if not facts:
        return None
    const = [h for h in seq.ante if not (free_vars(h) & changed)]
    body = f.program.body
    for _ in range(MAX_LOOP_ROUNDS):
        kept = []
        for c in facts:
            scratch = ProofSession(Sequent(tuple(facts) + tuple(const), (Box(body, c),)),
                                   timeout=min(GUESS_TIMEOUT, session.timeout),
                                   budget=session.budget)      # the entry's steps too
            auto(scratch)
            if scratch.proved:
                kept.append(c)
        if kept == facts:
            break
        facts = kept
        if not facts:
            return None
    return conj(facts) if facts else None


# ───────────────────────────── ODEs ─────────────────────────────

def prove_ode(session: ProofSession, g: int, pos: int) -> list[int]:
    """Prove ``[x'=f&Q]P`` at ``pos``: annotated cuts first, then the postcondition.

    When P is not first-order (``[x'=f&Q][β]R``: more program follows the ODE), the ODE is
    summarised by differential cuts — the annotations, then every candidate invariant that
    proves (:func:`ode_candidates`), or else the ODE's polynomial solution — and differential
    weakening leaves ``Γc, Q ∧ C ⊢ [β]R`` for symbolic execution to continue.  Returns those
    continuation goals (none when P is first-order).  With ``dl verify --sos``
    (:data:`dl.tactics.sos.SOS_SEARCH`) a first-order P that nothing else proves is tried
    last with an SOS barrier certificate."""
    f = session.sequent(g).at(pos)
    if not is_first_order(f.body):
        return _ode_then_program(session, g, pos)
    from dl.tactics.sos import SOS_SEARCH
    if SOS_SEARCH.enabled and _by_sos_last(session, g, pos):
        return []
    _prove_first_order_ode(session, g, pos)
    return []


def _by_sos_last(session: ProofSession, g: int, pos: int) -> bool:
    """With ``--sos``: the other methods first (only a complete proof counts), then an SOS
    barrier certificate (:mod:`dl.tactics.sos`); False (nothing changed) if neither closes
    the goal — the other methods then run once more to leave their informative open goals."""
    from dl.tactics.sos import sos_barrier
    for route in (_prove_first_order_ode, sos_barrier):
        try:
            with session.attempt():
                _closes(session, lambda: route(session, g, pos))
            return True
        except TacticFailed:
            continue
    return False


def _prove_first_order_ode(session: ProofSession, g: int, pos: int) -> None:
    """:func:`prove_ode` for a first-order postcondition."""
    f = session.sequent(g).at(pos)
    ode: ODE = f.program
    if ode.invariants:
        g, cuts = resolve_old(session, g, ode_annotations(session, g, ode), ode_pos=pos)
        for i, c in enumerate(cuts):
            cut_goal, g = session.apply(g, "dC", pos, c, labels=[f"cut {i + 1}: {_short(c)}", ""],
                                        detail=str(c))
            prove_ode_invariant(session, cut_goal, pos)
        try:
            with session.attempt():
                _by_dW(session, g, pos, f.body, ode)
            return
        except TacticFailed:
            pass
        # the annotations alone do not give the postcondition by dW: the facts that are
        # invariant besides them may (KeYmaera X's ODE cuts such facts too); only a
        # complete proof counts, else dW's failure below says why
        try:
            with session.attempt():
                _closes(session, lambda: _by_candidate_cuts(session, g, pos, f.body))
            return []
        except TacticFailed:
            pass
    else:
        # the postcondition alone may not be inductive: cut the facts that are (bounded list),
        # then try again; only a complete proof counts, else the plain attempt explains why
        try:
            with session.attempt():
                _closes(session, lambda: _by_candidate_cuts(session, g, pos, f.body))
            return
        except TacticFailed:
            pass
        if sympy_bridge.polynomial_solution(ode, "s", {x: x for x in ode.variables}) is None:
            # not solvable (solve is tried below): conserved quantities may carry the proof
            try:
                with session.attempt():
                    h = _integral_cuts(session, g, pos)
                    (h,) = session.apply(h, "dW", pos, labels=["first integrals"])
                    _close(session, [h])
                return
            except TacticFailed:
                pass
    prove_ode_invariant(session, g, pos, explain_by_dW=bool(ode.invariants))


#: at most this many candidate invariants are tried per ODE (each costs a few z3 calls)
MAX_CANDIDATES = 10


def _closes(session: ProofSession, fn) -> None:
    """Run ``fn``; raise TacticFailed (so an enclosing ``attempt`` rolls back) unless every
    goal it made is closed."""
    before = set(session.goals())
    fn()
    if set(session.goals()) - before:
        raise TacticFailed("left goals open")


def ode_candidates(session: ProofSession, g: int, pos: int) -> list[Formula]:
    """Candidate invariants for the ODE at ``pos`` where none is annotated, in KeYmaera X's
    spirit: the first-order facts of the context that the ODE can change (the loop invariant
    is among them after the loop rule), the conjuncts of the postcondition reached after the
    programs that follow, and the ODE's own domain conjuncts are not needed (dW keeps them).
    Facts the ODE cannot change need no cut: the ODE rules keep them as constant context."""
    seq = session.sequent(g)
    f = seq.at(pos)
    changed = bound_vars(f.program)
    out: list[Formula] = []
    limit = MAX_CANDIDATES + min(len(session.hints), MAX_CANDIDATES)   # hints come on top

    def add(c):
        if (is_first_order(c) and free_vars(c) & changed and c not in out
                and not isinstance(c, (Or,)) and len(out) < limit):
            out.append(c)

    for h in session.hints:           # the entry's own tactic's cuts and invariants first
        add(h)
    for h in seq.ante:
        for c in _conjuncts(h):
            add(c)
    body = f.body
    while isinstance(body, Box) or isinstance(body, Imply):
        body = body.body if isinstance(body, Box) else body.right
    for c in _conjuncts(body):
        add(c)
    # generated: the sign conditions of the ODE's Darboux polynomials (each proved by dbx if
    # it is cut; one that does not hold initially fails at its first z3 call)
    for p, _cofactor in _darboux_of(f.program):
        for op in (">", "<", "="):
            add(Cmp(op, p, Number(0)))
    return out


_DARBOUX_CACHE: dict = {}


def _darboux_of(ode: ODE) -> list:
    """The ODE's Darboux polynomials (:func:`dl.tactics.ode_invariants.darboux_polynomials`),
    computed once per ODE: auto asks again on every branch that reaches it."""
    from dl.tactics.ode_invariants import darboux_polynomials
    key = (ode.equations,)
    if key not in _DARBOUX_CACHE:
        if len(_DARBOUX_CACHE) > 256:
            _DARBOUX_CACHE.clear()
        _DARBOUX_CACHE[key] = darboux_polynomials(ode)
    return _DARBOUX_CACHE[key]


def _conjuncts(f: Formula) -> list[Formula]:
    if isinstance(f, And):
        return _conjuncts(f.left) + _conjuncts(f.right)
    return [f]


def _quick_invariant(session: ProofSession, g: int, pos: int) -> None:
    """Prove ``[x'=f&Q]C`` completely by the cheap methods (no solving), or raise."""
    f = session.sequent(g).at(pos)
    c, ode = f.body, f.program
    for method in (_by_vacuous, _by_dW, _by_dI, _by_darboux, _by_barrier):
        try:
            with session.attempt():
                if not method(session, g, pos, c, ode):
                    raise TacticFailed("not applicable")
                return
        except TacticFailed:
            continue
    if isinstance(c, And):
        (h,) = session.apply(g, "box_and", pos)
        left, right = session.apply(h, "andR", pos, labels=[_short(c.left), _short(c.right)])
        _quick_invariant(session, left, pos)
        _quick_invariant(session, right, pos)
        return
    raise TacticFailed(f"{c} is not a (cheap) invariant")


def _cut_candidates(session: ProofSession, g: int, pos: int, cuts: list[Formula],
                    required: bool) -> tuple[int, int]:
    """Differentially cut each formula of ``cuts`` that proves as an invariant (in order, so
    later ones may use earlier ones); with ``required`` every cut must prove.  Returns the
    remaining goal and the number of cuts made."""
    made = 0
    for c in cuts:
        try:
            with session.attempt():
                cut_goal, rest = session.apply(g, "dC", pos, c,
                                               labels=[f"cut: {_short(c)}", ""], detail=str(c))
                if required:
                    prove_ode_invariant(session, cut_goal, pos)
                else:
                    _quick_invariant(session, cut_goal, pos)
            g = rest
            made += 1
        except TacticFailed:
            if required:
                raise
    return g, made


def _by_candidate_cuts(session: ProofSession, g: int, pos: int, post: Formula) -> None:
    cands = [c for c in ode_candidates(session, g, pos) if c != post]
    if not cands:
        raise TacticFailed("no candidate invariants")
    g, made = _cut_candidates(session, g, pos, cands, required=False)
    if not made:
        raise TacticFailed("no candidate invariant proves")
    prove_ode_invariant(session, g, pos)


def _ode_then_program(session: ProofSession, g: int, pos: int) -> list[int]:
    """``[x'=f&Q][β]R``: cut invariants C into the ODE, then ``Γc, Q ∧ C ⊢ [β]R`` by dW.

    Strategies, each kept only if everything after it proves (so a wrong guess costs time,
    never soundness, and the kernel checks every step): (1) the annotations and the candidate
    invariants that prove; (2) the ODE's polynomial solution (as in :func:`solve`); if neither
    closes everything, (1) again, leaving its open goals to say why."""
    f = session.sequent(g).at(pos)
    ode: ODE = f.program
    annotated: list[Formula] = []
    if ode.invariants:
        g, annotated = resolve_old(session, g, ode_annotations(session, g, ode), ode_pos=pos)

    def by_cuts() -> list[int]:
        h, _ = _cut_candidates(session, g, pos, annotated, required=True)
        others = [c for c in ode_candidates(session, h, pos) if c not in annotated]
        h, _ = _cut_candidates(session, h, pos, others, required=False)
        return session.apply(h, "dW", pos, labels=["after the ODE"])

    def by_solution() -> list[int]:
        h = _solution_cuts(session, g, pos)
        return session.apply(h, "dW", pos, labels=["after the ODE (solved)"])

    def by_integrals() -> list[int]:
        h = _integral_cuts(session, g, pos)
        return session.apply(h, "dW", pos, labels=["after the ODE (first integrals)"])

    if _NESTING[0] >= MAX_NESTING:
        # each strategy re-runs everything after the ODE: nested ODEs would multiply that
        return by_cuts()
    _NESTING[0] += 1
    try:
        for strategy in (by_cuts, by_solution, by_integrals):
            try:
                with session.attempt():
                    rest = strategy()
                    _closes(session, lambda: auto_goals(session, rest))
                return []
            except TacticFailed:
                continue
    finally:
        _NESTING[0] -= 1
    return by_cuts()


#: how many ODE-then-program choices may be tried inside one another before auto commits to
#: the first strategy (bounds the work on long sequences of ODEs)
MAX_NESTING = 2
_NESTING = [0]


def auto_goals(session: ProofSession, goals: list[int]) -> None:
    for h in goals:
        auto(session, h)


def prove_ode_invariant(session: ProofSession, g: int, pos: int,
                        explain_by_dW: bool = False) -> None:
    """Prove ``[x'=f&Q]C``: try each ODE method; if all fail, leave dI's (or, after a chain
    of annotated cuts, dW's) failing obligation open and say why."""
    f = session.sequent(g).at(pos)
    c, ode = f.body, f.program
    methods = [_by_vacuous, _by_split, _by_forall, _by_constant_premise, _by_dI, _by_dW,
               _by_darboux, _by_barrier, _by_solve, _by_radical]
    before = set(session.goals())
    for method in methods:
        try:
            with session.attempt():
                if not method(session, g, pos, c, ode):
                    raise TacticFailed("not applicable")
                # after annotated cuts, only a method that closes everything counts: otherwise
                # the informative failure is dW's (the cuts do not imply the postcondition)
                if explain_by_dW and set(session.goals()) - before:
                    raise TacticFailed("left goals open")
                return
        except TacticFailed:
            continue
    if explain_by_dW:
        (h,) = session.apply(g, "dW", pos, labels=["dW: the cuts do not imply the postcondition"])
        ask(session, h)
        return
    _explain_failure(session, g, pos, c, ode)


def _close(session: ProofSession, goals, labels=None) -> None:
    """Each goal must close by arithmetic; record the obligations."""
    for h in goals:
        if not ask(session, h):
            raise TacticFailed(session.notes.get(h, "arithmetic failed"))


def _by_vacuous(session, g, pos, c, ode) -> bool:
    if free_vars(c) & bound_vars(ode):
        return False
    (h,) = session.apply(g, "vacuous", pos, labels=["constant along the ODE"])
    _close(session, [h])
    return True


def _by_split(session, g, pos, c, ode) -> bool:
    """``[ode](A ∧ B)`` as ``[ode]A`` and ``[ode]B``; where that does not prove both, the
    conjunction as a whole by real induction (a conjunct alone need not be invariant), and
    only then the split again, to leave its open goals."""
    if not isinstance(c, And):
        return False

    def split():
        (h,) = session.apply(g, "box_and", pos)
        left, right = session.apply(h, "andR", pos, labels=[_short(c.left), _short(c.right)])
        prove_ode_invariant(session, left, pos)
        prove_ode_invariant(session, right, pos)
    if _SPLIT_DEPTH[0] or not _radical_applies(c, ode):
        split()
        return True
    # the outermost split only: the retry costs the split once more, nested splits would
    # multiply it (a conjunction of k conjuncts is k-1 nested splits)
    _SPLIT_DEPTH[0] += 1
    try:
        try:
            with session.attempt():
                _closes(session, split)
            return True
        except TacticFailed:
            pass
        try:
            with session.attempt():
                if _by_radical(session, g, pos, c, ode):
                    return True
        except TacticFailed:
            pass
        split()
    finally:
        _SPLIT_DEPTH[0] -= 1
    return True


_SPLIT_DEPTH = [0]

#: real induction and dRI are tried by auto only on ODEs of at most this many equations and
#: postconditions of at most this many comparisons (their premises grow with both)
RADICAL_MAX_EQUATIONS = 6
RADICAL_MAX_ATOMS = 4


def _radical_applies(c, ode) -> bool:
    return (len(ode.equations) <= RADICAL_MAX_EQUATIONS
            and len(list(_comparisons(c))) <= RADICAL_MAX_ATOMS)


def _by_forall(session, g, pos, c, ode) -> bool:
    """``[ode]∀e (A(e) → B(e))`` with e not in the ODE: fix a fresh e, assume A, prove [ode]B."""
    if not isinstance(c, Forall):
        return False
    (h,) = session.apply(g, "box_forall", pos)
    (h,) = session.apply(h, "allR", pos)
    inner = session.sequent(h).at(pos)
    if isinstance(inner, Box) and isinstance(inner.body, Imply):
        (h,) = session.apply(h, "box_implies_constant", pos)
    prove_ode_invariant(session, h, pos)
    return True


def _by_constant_premise(session, g, pos, c, ode) -> bool:
    """``[ode](A → B)`` with A about constants of the ODE (``a = -b -> v = v0 - b*t``):
    assume A, prove ``[ode]B``."""
    if not isinstance(c, Imply) or free_vars(c.left) & bound_vars(ode):
        return False
    (h,) = session.apply(g, "box_implies_constant", pos)
    prove_ode_invariant(session, h, pos)
    return True


def _by_dW(session, g, pos, c, ode) -> bool:
    (h,) = session.apply(g, "dW", pos, labels=["dW"])
    _close(session, [h])
    return True


def _by_dI(session, g, pos, c, ode) -> bool:
    init, step = session.apply(g, "dI", pos, labels=["dI init", "dI step"], detail=str(c))
    _close(session, [init, step])
    return True


def _by_darboux(session, g, pos, c, ode) -> bool:
    if not isinstance(c, Cmp) or c.op == "!=":
        return False
    p = Minus(c.left, c.right) if c.op in ("=", ">=", ">") else Minus(c.right, c.left)
    cofactor = sympy_bridge.darboux_cofactor(p, ode)
    if cofactor is not None:
        candidates = [cofactor]
    elif c.op != "=":
        # a Darboux inequality: a quotient of p' by p by full multivariate division (p' =
        # g·p + r; the premise p' ≥ g·p then asks r ≥ 0 in the domain and the constant context,
        # as KeYmaera X's and HHLPy's dbx do) — the orders give different quotients, and the
        # constant context (b = 2*s) may make either a cofactor; the first that proves is kept
        from dl.tactics.ode_radical import quotient_modulo
        candidates = [q for q in [quotient_modulo(p, ode, ())] if q not in (None, Number(0))]
        candidates += [q for q in sympy_bridge.darboux_quotients(p, ode)
                       if q not in candidates and q != Number(0)]
    else:
        candidates = []
    for i, cofactor in enumerate(candidates):
        try:
            with session.attempt():       # (the caller's attempt undoes the last one's failure)
                init, step = session.apply(g, "dbx", pos, cofactor,
                                           labels=["dbx init", "Darboux step"],
                                           detail=f"cofactor {cofactor}")
                _close(session, [init, step])
            return True
        except TacticFailed:
            if i + 1 == len(candidates):
                raise
    return False


def _by_barrier(session, g, pos, c, ode) -> bool:
    if not isinstance(c, Cmp) or c.op not in (">=", "<=", ">", "<"):    # the strict barrier too
        return False
    init, step = session.apply(g, "barrier", pos, labels=["barrier init", "barrier step"])
    _close(session, [init, step])
    return True


def _by_radical(session, g, pos, c, ode) -> bool:
    """KeYmaera X's complete method for equations and for closed or open semialgebraic
    postconditions (:mod:`dl.tactics.ode_radical`): dRI with the equation's rank and
    cofactors, or real induction with higher Lie derivatives."""
    from dl.tactics.ode_radical import by_dRI, by_real_induction, normalized_postcondition
    if not _radical_applies(c, ode):
        return False
    h = normalized_postcondition(session, g, pos)
    return by_dRI(session, h, pos) or by_real_induction(session, h, pos)


def _by_solve(session, g, pos, c, ode) -> bool:
    solve(session, g, pos)
    return True


def _explain_failure(session, g, pos, c, ode) -> None:
    """Leave the goal open in the most informative way: dI's obligations with the Lie
    derivative spelled out, or dW's if dI does not apply."""
    try:
        init, step = session.apply(g, "dI", pos, labels=["dI init", "dI step"], detail=str(c))
    except TacticFailed:
        (h,) = session.apply(g, "dW", pos, labels=["dW"])
        ask(session, h)
        return
    ask(session, init)
    if not ask(session, step) and session.obligations:
        rec = session.obligations[-1]
        derivs = _lie_text(c, ode)
        note = session.notes.get(step, "")
        rec.reason = f"{derivs}; {note}" if note else derivs
        session.notes[step] = rec.reason


def _lie_text(c: Formula, ode: ODE) -> str:
    from dl.arith import poly
    parts = []
    for cmp in _comparisons(c):
        t = Minus(cmp.left, cmp.right)
        try:
            # the expanded polynomial, printed in dL syntax: sympy.simplify (and importing
            # sympy) would cost far more than the proof attempt that failed
            d, diff = poly.to_text(poly.lie_derivative(t, ode)), poly.to_text(poly.from_term(t))
        except (poly.NotPolynomial, RecursionError):
            try:
                d = sympy_bridge.lie_derivative(t, ode)
            except sympy_bridge.NotPolynomial:
                continue
            diff = sympy_bridge.to_sympy(t).expand()
        word = {"=": "must be 0", "!=": "must be 0", ">=": "may be negative",
                ">": "may be negative", "<=": "may be positive", "<": "may be positive"}[cmp.op]
        parts.append(f"Lie derivative of {diff} is {d}, which {word}")
    return "; ".join(parts) if parts else "the Lie derivative condition fails"


def _comparisons(f: Formula):
    match f:
        case Cmp():
            yield f
        case And(l, r) | Or(l, r):
            yield from _comparisons(l)
            yield from _comparisons(r)


# ───────────────────────────── solving ─────────────────────────────

def solve(session: ProofSession, g: int, pos: int) -> None:
    """Prove ``[x'=f&Q]P`` from the ODE's polynomial solution, entirely by kernel rules:

    1. discrete ghosts ``x_0 = x`` for the initial values, and a copy of every context fact
       about ``x`` restated about ``x_0`` (so it survives the ODE), and the domain at the start;
    2. a clock ``s' = 1`` from ``s = 0`` (differential ghost);
    3. differential cuts ``s >= 0`` and ``x = X(x_0, s)`` for each variable, each by dI;
    4. dW, and real arithmetic for the postcondition.
    """
    g = _solution_cuts(session, g, pos)
    (h,) = session.apply(g, "dW", pos, labels=["solve: postcondition"])
    _close(session, [h])


def _solution_cuts(session: ProofSession, g: int, pos: int) -> int:
    """Steps 1–3 of :func:`solve`; returns the goal with the solution cut into the domain."""
    ode: ODE = session.sequent(g).at(pos).program
    names = set(session.sequent(g).names())
    initial: dict[str, str] = {}
    for x in ode.variables:
        x0 = fresh_name(x, names)
        names.add(x0)
        initial[x] = x0
    clock = fresh_name("s", names)
    solution = sympy_bridge.polynomial_solution(ode, clock, initial)
    if solution is None:
        raise TacticFailed("no polynomial solution")
    g, freeze = _freeze_initial(session, g, pos, initial)
    (g,) = session.apply(g, "dG", pos, clock, Number(0), Number(1), detail=f"clock {clock}'=1")
    (g,) = session.apply(g, "existsR_assign", pos, Number(0))
    (g,) = session.apply(g, "assignb_eq", pos)
    cuts = [Cmp(">=", Var(clock), Number(0))] + [Cmp("=", Var(x), solution[x]) for x in solution]
    for c in cuts:
        cut_goal, g = session.apply(g, "dC", pos, c, labels=[f"solve: {_short(c)}", ""])
        init, step = session.apply(cut_goal, "dI", pos, labels=["dI init", "dI step"])
        _close(session, [init, step])
    return g


def _freeze_initial(session: ProofSession, g: int, pos: int,
                    initial: dict[str, str] | None = None) -> tuple[int, dict]:
    """Discrete ghosts ``x_0 = x`` for the ODE's variables, the context's facts about them
    restated about ``x_0`` (cut, proved by arithmetic from the ghosts), and the domain at the
    start as a differential cut.  Constant facts survive dW; so the initial state does too."""
    ode: ODE = session.sequent(g).at(pos).program
    if initial is None:
        names = set(session.sequent(g).names())
        initial = {}
        for x in ode.variables:
            initial[x] = fresh_name(x, names)
            names.add(initial[x])
    seq = session.sequent(g)
    context = [h for h in seq.ante if is_first_order(h) and free_vars(h) & set(ode.variables)]
    # a fact on the right (a negated test, after notL) is the fact ¬h on the left
    context += [Not(h) for i, h in enumerate(seq.succ)
                if i + 1 != pos and is_first_order(h) and free_vars(h) & set(ode.variables)]
    for x, x0 in initial.items():
        (g,) = session.apply(g, "ghost", x0, Var(x), detail=f"initial value of {x}")
    freeze = {x: Var(x0) for x, x0 in initial.items()}
    for h in context:
        frozen = substitute(h, freeze)
        show, g = session.apply(g, "cut", frozen, labels=["solve: initial facts", ""])
        _close(session, [show])
    if free_vars(ode.domain) & set(ode.variables):
        # the domain held initially (a run starts inside it): Q(x_0) is a constant cut whose
        # dI proof uses the domain at the start (Γ, Q ⊢ Q(x_0) with x_0 = x); its derivative
        # condition is trivial.  Without it only the domain at the end would survive dW.
        q0 = substitute(ode.domain, freeze)
        try:
            with session.attempt():
                cut_goal, rest = session.apply(g, "dC", pos, q0,
                                               labels=["solve: domain initially", ""])
                init, step = session.apply(cut_goal, "dI", pos, labels=["dI init", "dI step"])
                _close(session, [init, step])
            g = rest
        except TacticFailed:
            pass
    return g, freeze


def _integral_cuts(session: ProofSession, g: int, pos: int) -> int:
    """Cut ``p(x) = p(x_0)`` for each polynomial first integral p the template search finds
    (:mod:`dl.tactics.ode_invariants`), and ``V(x) <= V(x_0)`` for a linear ODE's Lyapunov
    function V, each proved by dI, after freezing the initial state."""
    from dl.tactics.ode_invariants import first_integrals, lyapunov_function
    ode: ODE = session.sequent(g).at(pos).program
    integrals = [("=", p) for p in first_integrals(ode)]
    # a linear ODE's quadratic Lyapunov function V (V' = -|x|^2): V(x) <= V(x_0), by dI
    lyapunov = lyapunov_function(ode)
    if lyapunov is not None:
        integrals.append(("<=", lyapunov))
    if not integrals:
        raise TacticFailed("no polynomial first integral or Lyapunov function")
    g, freeze = _freeze_initial(session, g, pos)
    made = 0
    for op, p in integrals:
        c = Cmp(op, p, substitute(p, freeze))
        try:
            with session.attempt():
                cut_goal, rest = session.apply(g, "dC", pos, c,
                                               labels=[f"first integral: {_short(c)}", ""])
                init, step = session.apply(cut_goal, "dI", pos, labels=["dI init", "dI step"])
                _close(session, [init, step])
            g = rest
            made += 1
        except TacticFailed:
            continue
    if not made:
        raise TacticFailed("no first integral proves")
    return g
