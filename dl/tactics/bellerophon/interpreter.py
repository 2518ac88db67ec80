"""Running a Bellerophon tactic tree on a goal of a :class:`ProofSession`: sequencing,
branching by label or order, alternatives and repetition (each attempt rolled back on
failure), and the helpers every tactic uses — positions, sub-positions, quoted arguments."""
from __future__ import annotations

from dl.parse import ParseError, Scope, expand, parse_formula, parse_program, parse_term
from dl.syntax import Formula, Term
from dl.tactics.bellerophon.positions import (
    GLUE_RULES, kx_chase_normal, kx_normal, kx_update, map_children, renames_to,
)
from dl.tactics.bellerophon.reader import parse_tactic
from dl.tactics.bellerophon.subpositions import resolve_marked, run_at_subposition
from dl.tactics.bellerophon.syntax import (
    Branch, Call, DoAll, Either, Nil, Optional, PosArg, Repeat, Seq, StrArg, UnsupportedTactic,
    Using, _Failed,
)
from dl.tactics.bellerophon.tactics import _TACTICS, Tactics
from dl.tactics.bellerophon.tactics_axioms import refused
from dl.tactics.core import ProofSession, TacticFailed

# ───────────────────────────── the interpreter ─────────────────────────────

# tactic name -> (implementation method name, side to search when no position is given)
_LABEL_SYNONYMS = {
    "init": "init", "base case": "init", "initial case": "init",
    "step": "step", "induction step": "step", "inductive step": "step",
    "post": "post", "use case": "post", "usecase": "post",
    "use": "use", "show": "show",
    "di init": "init", "di step": "step",           # KeYmaera X's dIRule branches
}


def _canon_label(label: str) -> str:
    lab = label.strip().lower()
    return _LABEL_SYNONYMS.get(lab, lab)


class Interpreter(Tactics):
    def __init__(self, session: ProofSession, entry=None, filename: str = "<tactic>",
                 lemmas: tuple = ()):
        self.s = session
        self.entry = entry
        self.lemmas = tuple(lemmas)     # the archive's entries, for useLemma
        self.filename = filename
        self.kx_label: dict[int, str] = {}
        self.kx_formula_label: dict[int, object] = {}   # equivR's "A&B" / "!A&!B"
        self.kx_order: dict[int, tuple[tuple, tuple]] = {}
        self.kx_positions = True     # read positions in KeYmaera X's sequent order

    # ── running ──
    def run(self, node, goals: list[int]) -> list[int]:
        if isinstance(node, Nil):
            return list(goals)
        if isinstance(node, Call):
            out: list[int] = []
            for g in goals:
                out.extend(self.call(node, g))
            return out
        if isinstance(node, Seq):
            for item in node.items:
                goals = self.run(item, goals)
            return goals
        if isinstance(node, DoAll):
            out = []
            for g in goals:
                out.extend(self.run(node.body, [g]))
            return out
        if isinstance(node, Branch):
            return self.branch(node, goals)
        if isinstance(node, Using):
            out = []
            for g in goals:
                out.extend(self.using(node, g))
            return out
        if isinstance(node, Either):
            out = []
            for g in goals:
                reasons = []
                for alt in node.alternatives:
                    try:
                        with self.s.attempt():
                            out.extend(self.run(alt, [g]))
                        break
                    except TacticFailed as exc:
                        reasons.append(str(exc))
                else:
                    raise _Failed("no alternative of | applies: " + "; ".join(reasons))
            return out
        if isinstance(node, Optional):
            out = []
            for g in goals:
                try:
                    with self.s.attempt():
                        out.extend(self.run(node.body, [g]))
                except TacticFailed:
                    out.append(g)
            return out
        if isinstance(node, Repeat):
            out = []
            work = list(goals)
            steps = 0
            while work:
                g = work.pop(0)
                steps += 1
                if steps > 1000:
                    out.append(g)
                    continue
                try:
                    with self.s.attempt():
                        new = self.run(node.body, [g])
                except TacticFailed:
                    out.append(g)
                    continue
                if new == [g]:
                    out.append(g)
                else:
                    work[:0] = new
            return out
        raise TypeError(f"not a tactic: {node!r}")

    def branch(self, node: Branch, goals: list[int]) -> list[int]:
        cases = node.cases
        if not goals:       # an earlier step (master, auto) closed everything: nothing to split
            return []
        if len(cases) != len(goals):
            raise _Failed(f"<(...) at line {node.line}:{node.col} has {len(cases)} branch(es) "
                          f"but there are {len(goals)} goal(s)")
        if cases and cases[0][0] is not None:
            by_label: dict[str, int] = {}
            for g in goals:
                lab = self.kx_label.get(g)
                if lab:
                    by_label.setdefault(_canon_label(lab), g)
            assigned: list[tuple[int, object]] = []
            used: set[int] = set()
            unmatched: list[tuple[str, object]] = []
            for i, (label, t) in enumerate(cases):
                g = by_label.get(_canon_label(label))
                if g is None or g in used:
                    g = self._goal_with_formula(label, [h for h in goals if h not in used])
                if g is None or g in used:
                    unmatched.append((label, t))
                    continue
                used.add(g)
                assigned.append((g, t))
            # formula labels that no goal holds (KeYmaera X's unfold keeps [a:=e] boxes that
            # ours executes): the goals left, in order — only the routing of branches
            # depends on it, and a wrong one fails; a word label ("Use") never pairs so
            left = [h for h in goals if h not in used]
            if unmatched and all(self._is_formula(lab, left[0]) for lab, _ in unmatched):
                assigned.extend(zip(left, (t for _, t in unmatched)))
            elif unmatched:
                label = unmatched[0][0]
                have = ", ".join(f'"{self.kx_label[h]}"' for h in goals if self.kx_label.get(h))
                raise _Failed(f'<(...) at line {node.line}:{node.col}: no goal labelled '
                              f'"{label}" (goals: {have or "unlabelled"})')
            order = {g: i for i, g in enumerate(goals)}
            assigned.sort(key=lambda p: order[p[0]])
        else:
            assigned = list(zip(goals, (t for _, t in cases)))
        out: list[int] = []
        for g, t in assigned:
            out.extend(self.run(t, [g]))
        return out

    def _is_formula(self, label: str, g: int) -> bool:
        """Whether a branch label reads as a formula with an operator (not a word)."""
        if label.strip().replace(" ", "").isalnum():
            return False
        try:
            self.formula(StrArg(label), g)
            return True
        except (ParseError, TacticFailed):
            return False

    def _goal_with_formula(self, label: str, goals: list[int]) -> int | None:
        """KeYmaera X 5 labels the branches of ``orL``, ``andR``, ``cut``, … by the formula
        each one gained (``<("w=1": …, "w=-1": …)``; ``equivR``'s by ``A&B`` and ``!A&!B``):
        the first of ``goals`` whose sequent holds ``label`` read as a formula (:func:`_holds`)
        and that the other goals do not all hold (None if the label is no formula or no goal
        holds it).  Only which branch runs which tactic depends on it, never a proof step."""
        try:
            f = self.formula(StrArg(label), goals[0]) if goals else None
        except (ParseError, TacticFailed):
            return None
        if f is None:
            return None
        named = [h for h in goals if self.kx_formula_label.get(h) == f]
        if named:
            return named[0]
        holding = [h for h in goals if _holds(f, self.s.sequent(h))]
        if not holding or (len(holding) == len(goals) > 1):
            return None
        return holding[0]

    def using(self, node: Using, g: int) -> list[int]:
        """``t using "f1 :: ... :: nil"``: hide every formula of g that is neither listed nor
        at the position ``t`` names (weakening: sound whatever is hidden), then run ``t``.
        KeYmaera X abbreviates the hidden formulas and gives them back to the goals ``t``
        leaves open.  A weakening cannot be undone, so when ``t`` leaves goals open here it
        is rolled back and run again on the whole goal: those goals keep the formulas, as
        KeYmaera X's do (only what ``t`` itself could use differs)."""
        seq = self.s.sequent(g)
        keep: set[int] = set()
        for arg in node.formulas:
            f = self.formula(arg, g)
            at = [p for p in range(-len(seq.ante), len(seq.succ) + 1) if p and seq.at(p) == f]
            if not at:
                raise _Failed(f"using line {node.line}:{node.col}: {arg} is not in the sequent")
            keep.update(at)
        body = node.body
        fixed: list[tuple[int, PosArg]] = []      # (our position, its argument) of the body's call
        if isinstance(body, Call):
            for a in body.args:
                if isinstance(a, PosArg) and a.search is None:
                    p = self.our_position(g, a.base)
                    keep.add(p)
                    fixed.append((p, a))
                elif isinstance(a, PosArg):
                    keep.update(self.candidates(body, g, a, "RL"))
        kept_formulas = {p: seq.at(p) for p, _ in fixed}
        original = body

        class _LeftOpen(TacticFailed):
            pass
        try:
            with self.s.attempt():
                h = g
                for p in sorted((p for p in range(-len(seq.ante), len(seq.succ) + 1)
                                 if p and p not in keep), key=abs, reverse=True):
                    (h,) = self.apply(h, "hide", p)
                if fixed:
                    args = list(body.args)
                    for p, a in fixed:
                        args[body.args.index(a)] = self._kx_position_of(h, kept_formulas[p], p > 0, a)
                    body = Call(body.name, tuple(args), body.line, body.col)
                left = self.run(body, [h])
                if left:
                    raise _LeftOpen("goals left open")
                return left
        except _LeftOpen:
            # KeYmaera X gives the hidden formulas back to the goals t leaves open; a
            # weakening cannot be undone, so t runs again on the whole goal instead
            return self.run(original, [g])

    def _kx_position_of(self, g: int, f, succ: bool, a: PosArg) -> PosArg:
        """The KeYmaera X position of formula f on one side of goal g (``a``'s sub-position)."""
        ante, suc = self.kx_sequent(g)
        i = (suc if succ else ante).index(f) + 1
        return PosArg(i if succ else -i, a.sub, line=a.line, col=a.col)

    def call(self, node: Call, g: int) -> list[int]:
        spec = _TACTICS.get(node.name)
        if spec is None:
            raise refused(node) or UnsupportedTactic(node.name, node.line, node.col)
        method, _side = spec
        try:
            with self.s.attempt():
                if any(isinstance(a, PosArg) and a.formula is not None and "#" in a.formula.text
                       for a in node.args):
                    node = resolve_marked(self, node, g)
                sub = [a for a in node.args if isinstance(a, PosArg) and a.sub]
                if sub:
                    return run_at_subposition(self, node, g, sub[0])
                return getattr(self, method)(node, g)
        except _Failed:
            raise
        except TacticFailed as exc:
            raise _Failed(f"{node} line {node.line}:{node.col}: {exc}") from exc

    # ── helpers ──
    def unsupported(self, node: Call, why: str) -> UnsupportedTactic:
        return UnsupportedTactic(str(node), node.line, node.col, why)

    def apply(self, g: int, rule: str, *args, labels=None, kx=None) -> list[int]:
        before = self.kx_sequent(g)
        eq = self.s.sequent(g).at(args[0]) if rule == "equivR" else None
        ids = self.s.apply(g, rule, *args, labels=labels)
        if eq is not None and len(ids) == 2:
            # KeYmaera X labels ↔R's premises "A&B" and "!A&!B" (whatever they hold)
            from dl.syntax import And, Not
            self.kx_formula_label[ids[0]] = And(eq.left, eq.right)
            self.kx_formula_label[ids[1]] = And(Not(eq.left), Not(eq.right))
        if kx:
            for h, lab in zip(ids, kx):
                self.kx_label[h] = lab
        for i, h in enumerate(ids):
            glue = rule in GLUE_RULES or (rule == "implyL" and i == 0)
            self.kx_order[h] = kx_update(before, self.s.sequent(h), glue)
        return ids

    # ── KeYmaera X's sequent order ──
    def kx_sequent(self, g: int) -> tuple[tuple, tuple]:
        """The formulas of goal g in the order KeYmaera X would have them (its propositional
        rules remove the formula and append the results at the end; the others rewrite in
        place).  Only the interpreter's numbering depends on it, never a proof step."""
        seq = self.s.sequent(g)
        got = self.kx_order.get(g)
        if not self.kx_positions:
            return (tuple(seq.ante), tuple(seq.succ))
        if got is None or sorted(map(str, got[0])) != sorted(map(str, seq.ante)) \
                or sorted(map(str, got[1])) != sorted(map(str, seq.succ)):
            got = (tuple(seq.ante), tuple(seq.succ))       # made outside the interpreter
            self.kx_order[g] = got
        return got

    def our_position(self, g: int, kx_pos: int) -> int:
        """KeYmaera X's position ``kx_pos`` of goal g as a position of our sequent."""
        ante, succ = self.kx_sequent(g)
        seq = self.s.sequent(g)
        side, ours = (succ, seq.succ) if kx_pos > 0 else (ante, seq.ante)
        i = abs(kx_pos) - 1
        if i >= len(side):
            raise TacticFailed(f"there is no position {kx_pos} (the {'succedent' if kx_pos > 0 else 'antecedent'} "
                               f"has {len(side)} formula(s))")
        f = side[i]
        # equal formulas earlier in KeYmaera X's order take the earlier of ours
        k = sum(1 for x in side[:i] if x == f)
        j = [n for n, x in enumerate(ours) if x == f][k]
        return j + 1 if kx_pos > 0 else -(j + 1)

    def _scope(self, g: int) -> Scope:
        names = set(self.s.sequent(g).names())
        if self.entry is None:
            return Scope((), names, strict=False)
        defs = tuple(self.entry.shared) + tuple(self.entry.definitions)
        return Scope(defs, names | set(self.entry.program_variables), strict=False)

    def _parse(self, arg, g: int, kind: str, allow_old: bool = False):
        if not isinstance(arg, StrArg):
            raise TacticFailed(f"expected a quoted {kind}, got {arg}")
        fn = {"formula": parse_formula, "term": parse_term, "program": parse_program}[kind]
        extra = {"allow_old": True} if allow_old else {}
        try:
            e = fn(arg.text, filename=self.filename, scope=self._scope(g), **extra)
        except ParseError as exc:
            line = arg.line + exc.line - 1
            col = arg.col + exc.col if exc.line == 1 else exc.col
            raise ParseError(self.filename, line, col, f"in the {kind} {arg}: {exc.message}") from None
        if self.entry is not None:
            e = expand(e, self.entry.all_definitions())
        return _without_expand_marks(e)

    def formula(self, arg, g: int) -> Formula:
        return self._parse(arg, g, "formula")

    def term(self, arg, g: int) -> Term:
        return self._parse(arg, g, "term")

    def split_args(self, node: Call):
        """(non-position arguments, the position argument or None)."""
        pos = [a for a in node.args if isinstance(a, PosArg)]
        other = [a for a in node.args if not isinstance(a, PosArg)]
        if len(pos) > 1:
            raise self.unsupported(node, "more than one position")
        return other, (pos[0] if pos else None)

    def candidates(self, node: Call, g: int, pos: PosArg | None, side: str) -> list[int]:
        seq = self.s.sequent(g)
        kante, ksucc = self.kx_sequent(g)
        succ = [self.our_position(g, i) for i in range(1, len(ksucc) + 1)]
        ante = [self.our_position(g, -i) for i in range(1, len(kante) + 1)]
        if pos is None:
            return {"R": succ, "L": ante, "RL": succ + ante, "LR": ante + succ}.get(side, succ + ante)
        if pos.search is None:
            if pos.sub:
                raise self.unsupported(node, f"sub-position {pos} (only top-level positions)")
            return [self.our_position(g, pos.base)]
        if pos.search == "_":
            return {"R": succ, "L": ante}.get(side, succ + ante)
        cands = {"R": succ, "L": ante, "Rlast": succ[-1:], "Llast": ante[-1:]}[pos.search]
        if pos.formula is not None:
            # 'R=="f" and 'R~="f" alike: f with the entry's definitions expanded, the very
            # formula (our sequents hold no unexpanded definition to unify with; KeYmaera X's
            # ~= would also unify f's own uninterpreted symbols, which we do not)
            f = self.formula(pos.formula, g)
            exact = [p for p in cands if seq.at(p) == f]
            if not exact:        # KeYmaera X reads -a*b as -(a*b): compare both normalised
                nf = kx_normal(f)
                exact = [p for p in cands if kx_normal(seq.at(p)) == nf]
            if not exact:        # a box KeYmaera X chased deep in the formula, ours whole
                cf = kx_chase_normal(f)
                exact = [p for p in cands if kx_chase_normal(seq.at(p)) == cf]
            if not exact:        # ~= unifies, its variables renamed one to one; == too where
                # one formula alone matches (our skolemizations rename the context where
                # KeYmaera X's may not have: k_0 for k)
                renamed = [p for p in cands if renames_to(nf, kx_normal(seq.at(p)))]
                exact = renamed if not pos.exact or len(renamed) == 1 else []
            cands = exact
            if not cands:
                raise TacticFailed(f"no formula {pos.formula.text} on the "
                                   f"{'right' if pos.search.startswith('R') else 'left'}")
        return cands

    def at_some(self, node: Call, g: int, fn, side: str) -> list[int]:
        """Run ``fn(pos)`` at the first candidate position where it applies."""
        _, pos = self.split_args(node)
        cands = self.candidates(node, g, pos, side)
        if not cands:
            raise TacticFailed("no formula to apply it to")
        if len(cands) == 1:
            return fn(cands[0])
        reasons = []
        for p in cands:
            try:
                with self.s.attempt():
                    return fn(p)
            except TacticFailed as exc:
                reasons.append(f"{p}: {exc}")
        raise TacticFailed("applies at no position (" + "; ".join(reasons[:3]) + ")")

    def descendants(self, before: set[int]) -> list[int]:
        return [h for h in self.s.goals() if h not in before]

    def close_qe(self, goals) -> None:
        for h in goals:
            if not self.s.qe(h):
                raise TacticFailed(f"QE: {self.s.notes.get(h, 'arithmetic failed')}")


def _holds(f, seq) -> bool:
    """Whether a branch label f describes sequent seq: f is one of its formulas, or a
    conjunction of facts of it (a conjunct ``X`` in the antecedent, ``!X`` with X in the
    succedent)."""
    from dl.syntax import And, Not
    if f in seq.ante or f in seq.succ:
        return True

    def fact(x) -> bool:
        if isinstance(x, And):
            return fact(x.left) and fact(x.right)
        return x in seq.ante or (isinstance(x, Not) and x.arg in seq.succ)
    return isinstance(f, And) and fact(f)


#: the tactic names the interpreter runs (besides nil/skip, doall, ?(t), t*, t | s, <( .. ))
SUPPORTED = tuple(sorted(_TACTICS))


def _check_supported(node) -> None:
    """Raise UnsupportedTactic for the first tactic name we cannot run (before running any)."""
    if isinstance(node, Call):
        if node.name not in _TACTICS:
            raise refused(node) or UnsupportedTactic(node.name, node.line, node.col)
    elif isinstance(node, (Seq,)):
        for t in node.items:
            _check_supported(t)
    elif isinstance(node, Either):
        for t in node.alternatives:
            _check_supported(t)
    elif isinstance(node, Branch):
        for _, t in node.cases:
            _check_supported(t)
    elif isinstance(node, (Repeat, Optional, DoAll, Using)):
        _check_supported(node.body)


#: tactics written by ``dl export`` number positions as our kernel orders the sequent
EXPORT_PREFIX = "dl export"


def run_tactic(session: ProofSession, gid: int, tactic, entry=None,
               filename: str = "<tactic>", kx_order: bool | None = None,
               lemmas: tuple = ()) -> list[int]:
    """Run a Bellerophon tactic (AST, text, or a TacticText) on goal ``gid``; returns the goals
    it leaves open.  Raises UnsupportedTactic (before any step, for an unknown tactic name;
    during the run for an unsupported argument shape), TacticFailed (message names the tactic
    and its line:col) or ParseError (bad tactic text or a bad formula argument).

    Positions are read in KeYmaera X's sequent order (``kx_order``), except for a tactic
    written by ``dl export`` (its name, or the entry's first tactic's name, starts with
    ``dl export``), whose positions are our kernel's.  ``lemmas``: the entries of the same
    archive that ``useLemma`` may name (each is proved again where it is used)."""
    if kx_order is None:
        name = getattr(tactic, "name", None)
        if name is None and entry is not None and entry.tactic() is not None:
            name = entry.tactic().name
        kx_order = not (name or "").startswith(EXPORT_PREFIX)
    if isinstance(tactic, str) or (hasattr(tactic, "text") and hasattr(tactic, "line")):
        tactic = parse_tactic(tactic, filename=filename)
    _check_supported(tactic)
    it = Interpreter(session, entry, filename, lemmas=lemmas)
    it.kx_positions = kx_order
    return it.run(tactic, [gid])


def _without_expand_marks(e):
    """``e`` with KeYmaera X's ``expand(t)`` marks read as ``t``: in a tactic's formula,
    ``expand(min(a,b))`` asks KeYmaera X to spell out min's cases; our arithmetic reads
    ``min``, ``max`` and ``abs`` as they are, so the mark changes nothing."""
    from dl.syntax import Apply
    if isinstance(e, Apply) and e.name == "expand" and len(e.args) == 1:
        return _without_expand_marks(e.args[0])
    return map_children(e, _without_expand_marks)
