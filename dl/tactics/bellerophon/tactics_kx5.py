"""More of KeYmaera X 5's tactics, each over our kernel: ``cohideR``/``cohideL``/``cohide``,
``simplify``/``fullSimplify``, ``propAuto``, ``hideFactsAbout``, the propositional identities
(``trueAnd``, ``notAnd``, ``doubleNegation``, …), ``edit``/``transform``, ``allL2R``/
``allR2L``, ``useLemma`` and ``boxd``.  (KeYmaera X 5's names of tactics we had already —
``closeT``, ``dWplus``, ``ODEinv``, ``chaseAt`` — are mapped in :mod:`.tactics`.)

Rewriting tactics (``edit``, ``transform``, ``allL2R``) are a ``cut`` of the new formula and
a real-arithmetic proof that it and the old one agree, from the first-order facts of the
context only: nothing here is trusted, every step is a kernel rule or ``QE``.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from dl.semantics import SubstitutionClash, free_vars, is_first_order, substitute
from dl.syntax import Cmp, Var, conj
from dl.tactics.bellerophon.syntax import Call, StrArg
from dl.tactics.core import TacticFailed

if TYPE_CHECKING:
    from dl.tactics.bellerophon.interpreter import Interpreter


class KX5Tactics:
    """The tactics of this module (mixed into the interpreter)."""

    def t_cohide(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``cohideR(p)``: keep only the formula at p (weakening, rule W)."""
        def run(p):
            if (node.name == "cohideR" and p < 0) or (node.name == "cohideL" and p > 0):
                raise TacticFailed(f"{node.name} needs a{'' if p > 0 else 'n'} "
                                   f"{'antecedent' if node.name == 'cohideL' else 'succedent'} position")
            return self.apply(g, "weaken", (p,) if p < 0 else (), (p,) if p > 0 else ())
        side = {"cohideR": "R", "cohideL": "L"}.get(node.name, "RL")
        return self.at_some(node, g, run, side)

    def t_simplify(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``simplify``/``fullSimplify``: KeYmaera X rewrites formulas into simpler equivalent
        ones, using the context.  Here, at a succedent position holding a first-order formula
        that real arithmetic proves from the first-order facts of the context, the formula
        becomes ``true`` (``cut true`` and ``QE``, as ``edit``) and the goal is closed (KeYmaera
        X's weaker simplifier may leave it, and its script go on); anywhere else, and when arithmetic does not prove it, the goal stays as
        it is.  Without a position, the same at every succedent position with a first-order
        formula (KeYmaera X simplifies the whole sequent, the succedent with the antecedent's
        facts: ``v0+k*0 < v0`` with ``lyap < v0`` known).  A step that changes nothing is
        sound (the goal still has to be proved); a later tactic that names a simplified
        formula by its text (``'L=="…"``) then does not find it and says so."""
        from dl.syntax import TRUE
        _, pos = self.split_args(node)
        if pos is None:
            return self._simplify_succedent(g, node.name)

        def run(p):
            a = self.s.sequent(g).at(p)
            if not is_first_order(a):
                return self._simplify_inside(g, p)
            if p < 0 or a == TRUE:
                return [g]
            try:
                with self.s.attempt():
                    (h,) = self._replace_by_arithmetic(g, p, TRUE, node.name)
            except TacticFailed:
                return [g]
            # the goal holds: closed here, so that the script's next steps (written for
            # KeYmaera X's weaker simplifier, which may leave the formula: implyR(1)) have
            # no goal to fail on
            return self.apply(h, "close_true", self.s.sequent(h).succ.index(TRUE) + 1)
        return self.at_some(node, g, run, "RL")

    def _simplify_succedent(self: "Interpreter", g: int, why: str) -> list[int]:
        """The whole sequent: an antecedent ``A → B`` whose ``A`` is itself a fact of the
        antecedent becomes ``B`` (``→L``, its ``⊢ A`` branch closed by ``id``); then each
        first-order succedent formula (not yet ``true``) that real arithmetic proves from the
        context's first-order facts becomes ``true``; the others stay."""
        from dl.syntax import TRUE, Imply
        changed = True
        while changed:
            changed = False
            seq = self.s.sequent(g)
            for i, f in enumerate(seq.ante):
                if isinstance(f, Imply) and f.left in seq.ante and f.left != f:
                    show, g = self.apply(g, "implyL", -(i + 1))
                    sh = self.s.sequent(show)
                    self.apply(show, "close", -(sh.ante.index(f.left) + 1), sh.succ.index(f.left) + 1)
                    changed = True
                    break
        for f in list(self.s.sequent(g).succ):
            if f == TRUE or not is_first_order(f):
                continue
            try:
                with self.s.attempt():
                    (g,) = self._replace_by_arithmetic(g, self.s.sequent(g).succ.index(f) + 1, TRUE, why)
                # the goal holds: closed here, so that the script's next steps (written for
                # KeYmaera X's weaker simplifier, which may leave the formula) have no goal
                return self.apply(g, "close_true", self.s.sequent(g).succ.index(TRUE) + 1)
            except TacticFailed:
                pass
            # the conjuncts that are facts of the antecedent go (KeYmaera X's simplifier
            # rewrites them to true, and true & B to B)
            ante = set(self.s.sequent(g).ante)
            kept = [c for c in _conjuncts(f) if c not in ante]
            if kept and len(kept) < len(_conjuncts(f)):
                try:
                    with self.s.attempt():
                        (g,) = self._replace_by_arithmetic(
                            g, self.s.sequent(g).succ.index(f) + 1, conj(kept), why)
                except TacticFailed:
                    pass
        return [g]

    def _simplify_inside(self: "Interpreter", g: int, p: int) -> list[int]:
        """``simplify`` of a formula with programs: each largest first-order sub-formula
        (outside programs) that real arithmetic proves valid on its own becomes ``true`` (CE,
        its premise ``⊢ A ↔ true`` by QE with no context), as KeYmaera X turns
        ``[x'=f&Q](Q->Q)`` into ``[x'=f&Q]true``; nothing else changes."""
        from dl.kernel.congruence import subformula
        from dl.syntax import TRUE
        from dl.tactics.bellerophon.subpositions import sub_paths
        whole = self.s.sequent(g).at(p)
        for path in [q for q in sub_paths(whole, is_first_order) if subformula(whole, q)[0] != TRUE]:
            try:
                with self.s.attempt():
                    main, side = self.apply(g, "CE", p, path, TRUE, labels=["", "simplify: valid"])
                    left, right = self.s.apply(side, "equivR", 1)
                    self.s.apply(left, "close_true", 1)
                    (h,) = self.s.apply(right, "hide", -1)
                    self.close_qe([h])
                    g = main
            except TacticFailed:
                continue
        return [g]

    def t_hideFactsAbout(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``hideFactsAbout("x::y::nil")``: hide every antecedent formula that mentions one
        of the variables (weakening)."""
        other, _ = self.split_args(node)
        if len(other) != 1 or not isinstance(other[0], StrArg):
            raise TacticFailed('hideFactsAbout takes "x::y::nil"')
        names = {n.strip() for n in other[0].text.split("::")} - {"nil", ""}
        seq = self.s.sequent(g)
        keep = tuple(-(i + 1) for i, f in enumerate(seq.ante) if not (free_vars(f) & names))
        if len(keep) == len(seq.ante):
            return [g]
        return self.apply(g, "weaken", keep, tuple(range(1, len(seq.succ) + 1)))

    def t_propAuto(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``propAuto``: propositional reasoning that must close the goal."""
        return self.t_propClose(node, g)

    def t_edit(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``edit("B", p)``/``transform("B", p)``: the formula A at p becomes B, when real
        arithmetic proves B → A (succedent) or A → B (antecedent) from the first-order facts
        of the context: ``cut B``, the agreement by ``QE``, and A hidden."""
        other, _ = self.split_args(node)
        if len(other) != 1:
            raise TacticFailed(f"{node.name} takes a formula and a position")
        b = self.formula(other[0], g)
        return self.at_some(node, g, lambda p: self._replace_by_arithmetic(g, p, b, node.name), "RL")

    def _replace_by_arithmetic(self: "Interpreter", g: int, p: int, b, why: str) -> list[int]:
        a = self.s.sequent(g).at(p)
        if a == b:
            return [g]
        if not (is_first_order(a) and is_first_order(b)):
            raise TacticFailed(f"{why} rewrites first-order formulas only here (not {a})")
        show, use = self.apply(g, "cut", b, labels=[f"{why}: new formula", f"{why}: agreement"])
        if p > 0:      # Γ, B ⊢ A by arithmetic; Γ ⊢ B, Δ (A hidden) goes on
            self._qe_from_facts(use, keep_succ=self.s.sequent(use).succ.index(a) + 1)
            rest = show
        else:          # Γ (with A) ⊢ B by arithmetic; Γ, B ⊢ Δ (A hidden) goes on
            self._qe_from_facts(show, keep_succ=len(self.s.sequent(show).succ))
            rest = use
        seq = self.s.sequent(rest)
        at = (seq.succ.index(a) + 1) if p > 0 else -(seq.ante.index(a) + 1)
        return self.apply(rest, "hide", at)

    def _qe_from_facts(self: "Interpreter", h: int, keep_succ: int) -> None:
        """Close h by QE from its first-order antecedent and succedent formula ``keep_succ``."""
        seq = self.s.sequent(h)
        ante = tuple(-(i + 1) for i, f in enumerate(seq.ante) if is_first_order(f))
        (h,) = self.apply(h, "weaken", ante, (keep_succ,))
        self.close_qe([h])

    def t_rewrite_equality(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``allL2R(p)``: with the equation ``x = e`` at p, x becomes e in every other
        first-order formula (``allR2L``: e = x the other way), each by ``cut`` and ``QE`` from
        the equation; formulas with programs stay as they are (KeYmaera X rewrites inside
        them where x is not bound)."""
        def run(p):
            eq = self.s.sequent(g).at(p)
            if p > 0 or not (isinstance(eq, Cmp) and eq.op == "="):
                raise TacticFailed(f"{node.name} needs an equation in the antecedent, not {eq}")
            x, e = (eq.left, eq.right) if node.name == "allL2R" else (eq.right, eq.left)
            if not isinstance(x, Var):
                raise self.unsupported(node, f"rewriting the term {x} (only a variable)")
            if x.name in free_vars(e):
                raise TacticFailed(f"{node.name}: {x} occurs in {e}")
            h = g
            for _ in range(500):
                seq = self.s.sequent(h)
                todo = [(q, f) for q in range(-len(seq.ante), len(seq.succ) + 1)
                        if q and (f := seq.at(q)) != eq and is_first_order(f)
                        and x.name in free_vars(f)]
                if not todo:
                    return [h]
                q, f = todo[0]
                try:
                    new = substitute(f, {x.name: e})
                except SubstitutionClash:
                    raise TacticFailed(f"{node.name}: {e} cannot replace {x} in {f}") from None
                show, use = self.apply(h, "cut", new, labels=[f"{node.name}", f"{node.name}: agreement"])
                if q > 0:
                    self._qe_with(use, [eq, new], f)
                    h = show
                    (h,) = self.apply(h, "hide", self.s.sequent(h).succ.index(f) + 1)
                else:
                    self._qe_with(show, [eq, f], new)
                    h = use
                    (h,) = self.apply(h, "hide", -(self.s.sequent(h).ante.index(f) + 1))
            raise TacticFailed(f"{node.name}: too many formulas to rewrite")
        return self.at_some(node, g, run, "L")

    def _qe_with(self: "Interpreter", h: int, facts: list, goal) -> None:
        """Close h by QE from exactly ``facts`` ⊢ ``goal`` (all formulas of h); where that
        question is not proved (a divisor the facts alone do not say is nonzero: ``bo > 0``
        elsewhere in the context), from every first-order fact of the context."""
        seq = self.s.sequent(h)
        ante = tuple(sorted({-(seq.ante.index(f) + 1) for f in facts}, reverse=True))
        try:
            with self.s.attempt():
                (k,) = self.apply(h, "weaken", ante, (seq.succ.index(goal) + 1,))
                self.close_qe([k])
            return
        except TacticFailed:
            pass
        ante = tuple(-(i + 1) for i, f in enumerate(seq.ante) if is_first_order(f))
        (h,) = self.apply(h, "weaken", ante, (seq.succ.index(goal) + 1,))
        self.close_qe([h])

    def t_useLemma(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``useLemma("name", "t")``: the Problem P of the entry ``name`` of the same archive,
        cut in as an assumption (``t`` then runs on Γ, P ⊢ Δ; without ``t`` the goal must be
        P itself).  Sound because the cut's other premise, ⊢ P, is proved here and now by
        that entry's own tactic (or ``auto`` if it has none) — never assumed because a
        lemma of that name exists; a lemma that uses itself is refused."""
        from dl.tactics.bellerophon.reader import parse_tactic
        other, _ = self.split_args(node)
        if not other or len(other) > 2 or not all(isinstance(a, StrArg) for a in other):
            raise TacticFailed('useLemma takes "lemma name" and an optional "tactic"')
        name = other[0].text
        lemma = self.lemma(name, node)
        p = lemma.expanded_problem()
        show, use = self.apply(g, "cut", p, labels=[f"lemma {name}", ""])
        (h,) = self.apply(show, "weaken", (), (len(self.s.sequent(show).succ),))
        self._prove_lemma(lemma, h, node)
        if len(other) == 1:
            return self.t_id(Call("id"), use)
        adapt = other[1]
        tactic = parse_tactic(adapt.text, line=adapt.line, col=adapt.col + 1,
                              filename=self.filename)
        return self.run(tactic, [use])

    def _prove_lemma(self: "Interpreter", lemma, h: int, node: Call) -> None:
        from dl.tactics.auto import auto
        from dl.tactics.bellerophon.reader import parse_tactic
        before = set(self.s.goals()) - {h}
        self.using_lemmas = getattr(self, "using_lemmas", ()) + (lemma.name,)
        try:
            tt = lemma.tactic()
            if tt is None:
                auto(self.s, h)
            else:
                inner = type(self)(self.s, lemma, self.filename, lemmas=self.lemmas)
                inner.using_lemmas = self.using_lemmas
                inner.run(parse_tactic(tt.text, line=tt.line or 1, filename=self.filename), [h])
        except TacticFailed as exc:           # said where useLemma stands, and the lemma's why
            raise TacticFailed(f"the lemma {lemma.name!r} is not proved: {exc}") from None
        finally:
            self.using_lemmas = self.using_lemmas[:-1]
        if self.descendants(before):
            raise TacticFailed(f"the lemma {lemma.name!r} is not proved by its own tactic")

    def lemma(self: "Interpreter", name: str, node: Call):
        if name in getattr(self, "using_lemmas", ()) or (self.entry is not None
                                                          and self.entry.name == name):
            raise TacticFailed(f"the lemma {name!r} uses itself")
        found = [e for e in self.lemmas if e.name == name]
        if not found:
            raise TacticFailed(f"no entry named {name!r} in this archive")
        if len(found) > 1:
            raise TacticFailed(f"{len(found)} entries are named {name!r}")
        if found[0].error:
            raise TacticFailed(f"the lemma {name!r} has an error: {found[0].error}")
        return found[0]

    def t_boxd(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``boxd``: KeYmaera X's ``[a]P ↔ ¬<a>¬P``: a box becomes ``¬<a>¬P`` and
        ``¬<a>¬P`` a box (``useAt("[] box")``, derived); a diamond ``<a>P`` becomes
        ``¬[a]¬P`` by our duality rule."""
        from dl.syntax import Box, Diamond, Not
        from dl.tactics.bellerophon.tactics_axioms import USE_AT, apply_rewrite

        def run(p):
            f = self.s.sequent(g).at(p)
            if isinstance(f, Box):
                return apply_rewrite(self, USE_AT[("[] box", "1")], g, p)
            if isinstance(f, Not) and isinstance(f.arg, Diamond) and isinstance(f.arg.body, Not):
                return apply_rewrite(self, USE_AT[("[] box", "0")], g, p)
            return self.apply(g, "diamond", p)
        return self.at_some(node, g, run, "RL")


    def t_prop_rewrite(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``trueAnd``, ``implyTrue``, ``notAnd``, ``doubleNegation``, …: a propositional
        identity A ↔ B (:data:`PROP_REWRITES`) rewrites the formula at the position, by CE
        with ⊢ A ↔ B proved propositionally (sub-positions: :mod:`.subpositions`)."""
        return self.at_some(node, g, lambda p: prop_rewrite(self, node.name, g, p, ()), "RL")


def _rewrite(name: str, a):
    from dl.syntax import And, FalseF, Imply, Not, Or, TrueF
    t = lambda f: isinstance(f, TrueF)     # noqa: E731
    shapes = {
        "trueAnd": lambda: a.right if isinstance(a, And) and t(a.left) else None,
        "andTrue": lambda: a.left if isinstance(a, And) and t(a.right) else None,
        "trueOr": lambda: a.left if isinstance(a, Or) and t(a.left) else None,
        "orTrue": lambda: a.right if isinstance(a, Or) and t(a.right) else None,
        "implyTrue": lambda: a.right if isinstance(a, Imply) and t(a.right) else None,
        "trueImply": lambda: a.right if isinstance(a, Imply) and t(a.left) else None,
        "falseImply": lambda: TrueF() if isinstance(a, Imply) and isinstance(a.left, FalseF) else None,
        "notAnd": lambda: Or(Not(a.arg.left), Not(a.arg.right))
        if isinstance(a, Not) and isinstance(a.arg, And) else None,
        "notOr": lambda: And(Not(a.arg.left), Not(a.arg.right))
        if isinstance(a, Not) and isinstance(a.arg, Or) else None,
        "notImply": lambda: And(a.arg.left, Not(a.arg.right))
        if isinstance(a, Not) and isinstance(a.arg, Imply) else None,
        "doubleNegation": lambda: a.arg.arg if isinstance(a, Not) and isinstance(a.arg, Not) else None,
    }
    b = shapes[name]()
    if b is None:
        raise TacticFailed(f"{name} does not apply to {a}")
    return b


#: the propositional identities run as tactics (each A ↔ B is proved, never assumed)
PROP_REWRITES = ("trueAnd", "andTrue", "trueOr", "orTrue", "implyTrue", "trueImply",
                 "falseImply", "notAnd", "notOr", "notImply", "doubleNegation")


def prop_rewrite(it: "Interpreter", name: str, g: int, p: int, path: tuple) -> list[int]:
    """Rewrite the sub-formula A at (p, path) of goal g by the identity ``name``: CE, and
    its premise ⊢ A ↔ B by ↔R and propositional steps."""
    from dl.kernel.congruence import subformula
    from dl.tactics.bellerophon.subpositions import _close_prop
    if not path:            # the whole formula: cut B, A ⊢ B (or B ⊢ A) propositionally
        a = it.s.sequent(g).at(p)
        b = _rewrite(name, a)
        show, use = it.apply(g, "cut", b, labels=[f"{name}", f"{name}: agreement"])
        check, rest = (use, show) if p > 0 else (show, use)
        seq = it.s.sequent(check)
        if p > 0:           # Γ, B ⊢ A, Δ: keep B ⊢ A
            (h,) = it.apply(check, "weaken", (-(seq.ante.index(b) + 1),), (seq.succ.index(a) + 1,))
        else:               # Γ (with A) ⊢ Δ, B: keep A ⊢ B
            (h,) = it.apply(check, "weaken", (-(seq.ante.index(a) + 1),), (seq.succ.index(b) + 1,))
        _close_prop(it, h)
        seq = it.s.sequent(rest)
        at = (seq.succ.index(a) + 1) if p > 0 else -(seq.ante.index(a) + 1)
        return it.apply(rest, "hide", at)
    a, _ = subformula(it.s.sequent(g).at(p), path)
    b = _rewrite(name, a)
    main, side = it.apply(g, "CE", p, path, b, labels=["", f"{name} as an equivalence"])
    left, right = it.apply(side, "equivR", 1)
    _close_prop(it, left)
    _close_prop(it, right)
    return [main]


KX5_TACTICS: dict[str, tuple[str, str]] = {
    "cohideR": ("t_cohide", "R"), "cohideL": ("t_cohide", "L"), "cohide": ("t_cohide", "RL"),
    "simplify": ("t_simplify", ""), "fullSimplify": ("t_simplify", ""),
    "propAuto": ("t_propAuto", ""), "hideFactsAbout": ("t_hideFactsAbout", ""),
    "expandAll": ("t_noop", ""),        # definitions are expanded when the entry is read
    "edit": ("t_edit", "RL"), "transform": ("t_edit", "RL"),
    "allL2R": ("t_rewrite_equality", "L"), "allR2L": ("t_rewrite_equality", "L"),
    "useLemma": ("t_useLemma", ""),
    "boxd": ("t_boxd", "RL"),
}
KX5_TACTICS.update({name: ("t_prop_rewrite", "RL") for name in PROP_REWRITES})


def _conjuncts(f) -> list:
    from dl.syntax import And
    return _conjuncts(f.left) + _conjuncts(f.right) if isinstance(f, And) else [f]
