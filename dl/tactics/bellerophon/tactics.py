"""The tactic table: every Bellerophon tactic name we run, as a method of :class:`Tactics`.

Each tactic is a kernel rule, a short fixed combination of kernel rules, or one of our own
tactics (``auto``, ``prove_ode``, ``solve``); nothing here is trusted.  The methods run on an
:class:`~dl.tactics.bellerophon.interpreter.Interpreter` (``self``), which supplies positions,
argument parsing and the session.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from dl.printer import pretty
from dl.semantics import all_vars, fresh_name, mentions_dual
from dl.syntax import (
    And, Assign, AssignAny, Box, Choice, Cmp, Compose, Diamond, Equiv, Exists, FalseF, Forall,
    Imply, Minus, Not, ODE, Or, Term, Test, TrueF, Var,
)
from dl.tactics.bellerophon.syntax import Call, StrArg
from dl.tactics.bellerophon.tactics_axioms import AXIOM_TACTICS, AxiomTactics
from dl.tactics.bellerophon.tactics_games import GAME_TACTICS, GameTactics
from dl.tactics.bellerophon.tactics_kx5 import KX5_TACTICS, KX5Tactics
from dl.tactics.bellerophon.tactics_stability import STABILITY_TACTICS, StabilityTactics
from dl.tactics.core import TacticFailed

if TYPE_CHECKING:
    from dl.tactics.bellerophon.interpreter import Interpreter


class Tactics(KX5Tactics, GameTactics, AxiomTactics, StabilityTactics):
    """The ``t_*`` tactic implementations (mixed into the interpreter)."""

    # ── propositional and first-order ──
    def t_rule(self, node: Call, g: int) -> list[int]:
        rule, side = _SIMPLE[node.name]
        if rule in ("allR", "existsL"):     # KeYmaera X's names: the context's x becomes x_0
            from dl.tactics.bellerophon.kx_naming import skolemize_as_kx
            return self.at_some(node, g, lambda p: skolemize_as_kx(self, g, p), side)
        return self.at_some(node, g, lambda p: self.apply(g, rule, p), side)

    def t_hide(self, node: Call, g: int) -> list[int]:
        side = {"hideL": "L", "hideR": "R"}.get(node.name, "RL")

        def run(p):
            if (side == "L" and p > 0) or (side == "R" and p < 0):
                raise TacticFailed(f"{node.name} needs an {'antecedent' if side == 'L' else 'succedent'} position")
            return self.apply(g, "hide", p)
        return self.at_some(node, g, run, side)

    def t_assignb(self, node: Call, g: int) -> list[int]:
        def run(p):
            try:
                with self.s.attempt():
                    return self.apply(g, "assignb", p)
            except TacticFailed:
                return self.apply(g, "assignb_eq", p)
        return self.at_some(node, g, run, "RL")

    def t_quant_inst(self, node: Call, g: int) -> list[int]:
        """allL(θ, pos) / existsR(θ, pos); without θ the variable itself.  existsR on a formula
        whose variable is bound inside (e.g. after dG) witnesses it by ``[x:=θ]P`` and, as
        KeYmaera X's existsR does (its assignb after the cut), executes that assignment:
        by substitution where admissible, else as the equation ``x=θ`` in the antecedent (the
        old x renamed), so the script's next step finds ``P`` at the position."""
        other, _ = self.split_args(node)
        kind = Forall if node.name == "allL" else Exists
        side = "L" if node.name == "allL" else "R"

        def run(p):
            f = self.s.sequent(g).at(p)
            if not isinstance(f, kind):
                raise TacticFailed(f"position {p} holds {f}, not a{'' if kind is Forall else 'n'} "
                                   f"{'universal' if kind is Forall else 'existential'} quantifier")
            t = self.term(other[0], g) if other else Var(f.names[0])
            try:
                with self.s.attempt():
                    return self.apply(g, node.name, p, t)
            except TacticFailed:
                if node.name != "existsR":
                    raise
                (h,) = self.apply(g, "existsR_assign", p, t)
                try:
                    with self.s.attempt():
                        return self.apply(h, "assignb", p)
                except TacticFailed:
                    return self.apply(h, "assignb_eq", p)
        return self.at_some(node, g, run, side)

    def t_cut(self, node: Call, g: int) -> list[int]:
        other, _ = self.split_args(node)
        if len(other) != 1:
            raise TacticFailed("cut takes one formula")
        c = self.formula(other[0], g)
        show, use = self.apply(g, "cut", c, labels=[f"cut {_short(c)}", ""], kx=["Show", "Use"])
        return [use, show]

    def t_ghost(self, node: Call, g: int) -> list[int]:
        other, _ = self.split_args(node)
        if not other or len(other) > 2:
            raise TacticFailed("discreteGhost takes a term and an optional ghost name")
        t = self.term(other[0], g)
        names = self.s.sequent(g).names() | all_vars(t)
        if len(other) == 2:
            if not isinstance(other[1], StrArg) or not other[1].text.strip().isidentifier():
                raise TacticFailed(f"the ghost name must be a variable, got {other[1]}")
            name = other[1].text.strip()
        else:
            name = fresh_name(t.name if isinstance(t, Var) else "z", set(names) | {getattr(t, "name", "z")})
        return self.apply(g, "ghost", name, t)

    # ── closing ──
    def t_id(self, node: Call, g: int) -> list[int]:
        seq = self.s.sequent(g)
        for i, a in enumerate(seq.ante):
            for j, b in enumerate(seq.succ):
                if a == b:
                    return self.apply(g, "close", -(i + 1), j + 1)
        if node.name == "close":
            for j, b in enumerate(seq.succ):
                if isinstance(b, TrueF):
                    return self.apply(g, "close_true", j + 1)
            for i, a in enumerate(seq.ante):
                if isinstance(a, FalseF):
                    return self.apply(g, "close_false", -(i + 1))
        raise TacticFailed("no formula occurs on both sides")

    def t_close_const(self, node: Call, g: int) -> list[int]:
        rule, side = ("close_true", "R") if node.name in ("closeTrue", "closeT") \
            else ("close_false", "L")
        return self.at_some(node, g, lambda p: self.apply(g, rule, p), side)

    def t_qe(self, node: Call, g: int) -> list[int]:
        self.close_qe([g])
        return []

    def t_nil(self, node: Call, g: int) -> list[int]:
        return [g]

    def t_done(self, node: Call, g: int) -> list[int]:
        raise TacticFailed("the goal is not closed")

    def t_prop(self, node: Call, g: int) -> list[int]:
        work, out = [g], []
        steps = 0
        while work:
            h = work.pop(0)
            steps += 1
            new = None if steps > 5000 else _prop_step(self, h)
            if new is None:
                out.append(h)
            else:
                work[:0] = new
        return out

    def t_unfold(self, node: Call, g: int) -> list[int]:
        """``unfold``/``normalize``: program structure and non-branching propositional steps,
        then, as KeYmaera X's, every goal that ``id``, ``closeT`` or ``closeF`` closes is
        closed (also a conjunction of facts on the right, the invariant our ``andL`` split) (a choice whose branch tests a fact that the context denies closes here)."""
        # KeYmaera X's order of the goals: a step on goal i leaves its first premise at i and
        # appends the others at the end (its core's Provable.apply); the first goal a step
        # applies to goes first.  Only which branch of a later <(…) is which depends on it.
        goals, done = [g], set()
        for _ in range(5000):
            i = next((k for k, h in enumerate(goals) if h not in done), None)
            if i is None:
                break
            h = goals[i]
            new = _unfold_step(self, h, node.name == "normalize")
            if new is None:
                done.add(h)
                continue
            goals[i:i + 1] = new[:1]
            goals.extend(new[1:])
        return [h for h in goals if not _closes_at_once(self, h)]

    def t_auto(self, node: Call, g: int) -> list[int]:
        from dl.tactics.auto import auto
        before = set(self.s.goals()) - {g}
        auto(self.s, g)
        return self.descendants(before)

    # ── programs ──
    def t_loop(self, node: Call, g: int) -> list[int]:
        other, _ = self.split_args(node)
        if len(other) != 1:
            raise TacticFailed("loop takes an invariant and a position")
        inv = self.formula(other[0], g)

        def run(p):
            from dl.tactics.games import induction
            h = self._split_constant_conjuncts(g, p)
            if mentions_dual(self.s.sequent(h).at(p)):
                # a game: the context-free induction rule with J as given, so that Step is
                # J ⊢ [a]J, the goal KeYmaera X's game tactics continue on (auto, which
                # has no tactic to follow, carries the constant facts: tactics.games);
                # KeYmaera X's order for a game is Init, Step, Post
                return self.apply(h, "game_loop", p, inv, labels=["Init", "Step", "Post"],
                                  kx=["Init", "Step", "Post"])
            init, step, post = induction(self.apply, self.s.sequent, h, p, inv,
                                         labels=["Init", "Step", "Post"],
                                         kx=["Init", "Step", "Post"])
            step, post = (self._invariant_first(k, inv) for k in (step, post))
            return [init, post, step]          # KeYmaera X's order for a system
        return self.at_some(node, g, run, "R")

    def t_con(self, node: Call, g: int) -> list[int]:
        """KeYmaera X's ``con("v", "J(v)", pos)``: Angel's repetition by a variant v that
        counts down (the kernel's game_converge): Init Γ ⊢ ∃v J(v), Use v≤0 ∧ J(v) ⊢ P,
        Step v>0 ∧ J(v) ⊢ <a>J(v-1), in KeYmaera X's order."""
        other, _ = self.split_args(node)
        if len(other) != 2:
            raise TacticFailed("con takes a variable, a formula and a position")
        if not isinstance(other[0], StrArg):
            raise TacticFailed("con takes the variant's name as a string")
        v = other[0].text.strip()
        j = self.formula(other[1], g)

        def run(p):
            init, step, use = self.apply(g, "game_converge", p, v, j,
                                         labels=["Init", "Step", "Use"],
                                         kx=["Init", "Step", "Use"])
            return [init, use, step]
        return self.at_some(node, g, run, "R")

    def t_loopRule(self, node: Call, g: int) -> list[int]:
        """KeYmaera X's ``loopRule(J)``: induction without context (Init Γ ⊢ J, Step J ⊢
        [a]J, Post J ⊢ P) — the kernel's game_loop, sound for systems and games alike."""
        other, _ = self.split_args(node)
        if len(other) != 1:
            raise TacticFailed("loopRule takes an invariant and a position")
        inv = self.formula(other[0], g)

        def run(p):
            init, step, post = self.apply(g, "game_loop", p, inv, labels=["Init", "Step", "Post"],
                                          kx=["Init", "Step", "Post"])
            return [init, step, post]
        return self.at_some(node, g, run, "R")

    def _invariant_first(self, g: int, inv) -> int:
        """KeYmaera X's loop cuts ``[a*](J ∧ c1 ∧ … ∧ ck)``, the ci every constant conjunct
        of the context, and splits it with ``andL('Llast)``, so in Step and Post the invariant
        is at -1 and the constant conjuncts follow it, one by one (ours keeps the constant
        facts whole where they were and adds J): split them (∧L) and number the goal as
        KeYmaera X does.  Returns the goal."""
        ante, succ = self.kx_sequent(g)
        if inv not in ante:
            return g
        rest = list(ante)
        rest.remove(inv)
        conjuncts = [c for f in rest for c in _conj_list(f)]
        label = self.kx_label.get(g)
        for _ in range(200):
            seq = self.s.sequent(g)
            i = next((i for i, f in enumerate(seq.ante) if isinstance(f, And) and f != inv), None)
            if i is None:
                break
            (g,) = self.s.apply(g, "andL", -(i + 1))
        if sorted(map(str, (inv, *conjuncts))) == sorted(map(str, self.s.sequent(g).ante)):
            self.kx_order[g] = ((inv,) + tuple(conjuncts), succ)
        if label is not None:
            self.kx_label[g] = label        # still KeYmaera X's "Step" / "Post"
        return g

    def _split_constant_conjuncts(self, g: int, p: int) -> int:
        """KeYmaera X's loop keeps the constant conjuncts of the context (``g>0`` inside
        ``x>=0 & g>0``); our loop rule keeps whole constant formulas, so split (andL) every
        antecedent conjunction that has a constant conjunct first."""
        from dl.semantics import bound_vars, free_vars
        f = self.s.sequent(g).at(p)
        if not isinstance(f, Box):       # dI(1.0), loop(1) on a non-box: an error, no traceback
            raise TacticFailed(f"position {p} holds {f}, not a box")
        if p < 0:                        # andL would move the antecedent formula at p
            return g
        changed = bound_vars(f.program)
        for _ in range(100):
            seq = self.s.sequent(g)
            for i, f in enumerate(seq.ante):
                if isinstance(f, And) and free_vars(f) & changed and any(
                        not (free_vars(c) & changed) for c in _conj_list(f)):
                    (g,) = self.apply(g, "andL", -(i + 1))
                    break
            else:
                return g
        return g

    # ── ODEs ──
    def t_dC(self, node: Call, g: int) -> list[int]:
        other, _ = self.split_args(node)
        if len(other) != 1:
            raise TacticFailed(f"{node.name} takes one formula and a position")
        c = self._parse(other[0], g, "formula", allow_old=True)
        g, c = self._ghost_old(g, c)

        def run(p):
            h = self._ghost_value_first(g, p)
            show, use = self.apply(h, "dC", p, c, labels=[f"dC {_short(c)}", ""], kx=["Show", "Use"])
            if node.name == "diffInvariant":
                show = self._split_constant_conjuncts(show, p)
                init, step = self.apply(show, "dI", p, labels=["dI init", "dI step"])
                self.close_qe([init, step])
                return [use]
            return [use, show]
        return self.at_some(node, g, run, "R")

    def _ghost_value_first(self, g: int, p: int) -> int:
        """``[t:=0][x'=f]P`` (what ``dG`` then ``existsR`` leave): the ghost's initial value as
        an equation first, so that the ODE is at the position for ``dC``, as in KeYmaera X."""
        f = self.s.sequent(g).at(p)
        if isinstance(f, Box) and isinstance(f.program, Assign) and isinstance(f.body, Box) \
                and isinstance(f.body.program, ODE):
            (g,) = self.apply(g, "assignb_eq", p)
        return g

    def _ghost_old(self, g: int, c):
        """``old(x)`` in a cut (KeYmaera X: x's value before the ODE) as a discrete ghost
        ``x_0 = x`` made now, before the ODE runs; the formula then speaks of ``x_0``."""
        from dl.semantics import free_vars, is_first_order, substitute
        from dl.tactics.annotations import _old_vars, _replace_old
        g, c = self._ghost_old_terms(g, c)
        mapping: dict[str, str] = {}
        for x in _old_vars(c):
            kept = self._old_ghost_of(g, x)
            if kept is not None:          # as KeYmaera X (findSubst): the ghost x_0 = x made
                mapping[x] = kept         # by an earlier old(x), still equal to x, reused
                continue
            name = fresh_name(x, self.s.sequent(g).names() | set(mapping.values()) | {x})
            (g,) = self.apply(g, "ghost", name, Var(x))
            mapping[x] = name
        if not mapping:
            return g, c
        # as KeYmaera X rewrites the context with the ghost's equation: the facts about x
        # restated about x_0, which the ODE cannot change (each cut proved by arithmetic)
        sigma = {x: Var(x0) for x, x0 in mapping.items()}
        facts = [c for h in self.s.sequent(g).ante for c in _conj_list(h)]
        for h in facts:           # conjunct by conjunct: each may then be constant on its own
            if is_first_order(h) and free_vars(h) & set(mapping) and not (
                    isinstance(h, Cmp) and h.op == "=" and isinstance(h.left, Var)
                    and h.left.name in mapping.values()):
                frozen = substitute(h, sigma)
                if frozen in self.s.sequent(g).ante:
                    continue
                show, g = self.apply(g, "cut", frozen, labels=["old(): initial facts", ""])
                self.close_qe([show])
        return g, _replace_old(c, mapping)

    def _old_ghost_of(self, g: int, x: str) -> str | None:
        """The name ``x_k`` of an antecedent equation ``x_k = x`` that no program of the goal
        changes (the ghost an earlier ``old(x)`` made, x not changed since), else None."""
        import re
        from dl.semantics import bound_vars
        seq = self.s.sequent(g)
        changed = set()
        for f in tuple(seq.ante) + tuple(seq.succ):
            for m in _modalities(f):
                changed |= bound_vars(m.program)
        for f in seq.ante:
            if (isinstance(f, Cmp) and f.op == "=" and isinstance(f.left, Var)
                    and f.right == Var(x) and re.fullmatch(re.escape(x) + r"_\d+", f.left.name)
                    and f.left.name not in changed):
                return f.left.name
        return None

    def _ghost_old_terms(self, g: int, c):
        """``old(e)`` of a term that is no variable: a discrete ghost ``o = e`` made now
        (kernel rule ghost), and ``old(e)`` read as ``o``."""
        from dl.syntax import Apply, Expr
        from dl.tactics.bellerophon.tactics_axioms import _replace_term
        found = []

        def walk(e):
            if isinstance(e, Apply) and e.name == "old" and len(e.args) == 1 \
                    and not isinstance(e.args[0], Var):
                if e not in found:
                    found.append(e)
                return
            for name in getattr(type(e), "__match_args__", ()):
                v = getattr(e, name)
                for u in (v if isinstance(v, tuple) else (v,)):
                    if isinstance(u, Expr):
                        walk(u)
        walk(c)
        for e in found:
            name = fresh_name("old", self.s.sequent(g).names() | all_vars(c))
            (g,) = self.apply(g, "ghost", name, e.args[0])
            c = _replace_term(c, e, Var(name))
        return g, c

    def t_dI(self, node: Call, g: int) -> list[int]:
        other, _ = self.split_args(node)
        if other and not (len(other) == 1 and isinstance(other[0], StrArg)
                          and other[0].text.strip("'") in ("full", "diffInd", "none", "cex")):
            raise self.unsupported(node, "dI with arguments other than a position")

        def run(p):
            # dI closes the goal, so splitting the context first changes no later position:
            # the constant conjuncts (g>0 in x>=0 & g>0) then reach the derivative premise
            h = self._split_constant_conjuncts(g, p)
            init, step = self.apply(h, "dI", p, labels=["dI init", "dI step"])
            self.close_qe([init, step])
            return []
        return self.at_some(node, g, run, "R")

    def t_dIRule(self, node: Call, g: int) -> list[int]:
        return self.at_some(node, g, lambda p: self.apply(g, "dI", p, labels=["dI init", "dI step"],
                                                          kx=["Init", "Step"]), "R")

    def t_dbx(self, node: Call, g: int) -> list[int]:
        other, _ = self.split_args(node)

        def run(p):
            # KeYmaera X normalises the postcondition (!x>1 is x<=1) and keeps the constant
            # conjuncts of the context; a conjunction is proved conjunct by conjunct, the
            # second with the first in the domain where alone it is no Darboux invariant
            from dl.tactics.ode_radical import normalized_postcondition, split_constant_conjuncts
            h = split_constant_conjuncts(self.s, g, p)
            h = normalized_postcondition(self.s, h, p)
            self._dbx(h, p, other)
            return []
        return self.at_some(node, g, run, "R")

    def _dbx(self, g: int, p: int, other) -> None:
        f = self.s.sequent(g).at(p)
        if isinstance(f, Box) and isinstance(f.program, ODE) and isinstance(f.body, And) and not other:
            c = f.body
            try:
                with self.s.attempt():
                    (h,) = self.apply(g, "box_and", p)
                    left, right = self.apply(h, "andR", p, labels=[_short(c.left), _short(c.right)])
                    self._dbx(left, p, other)
                    self._dbx(right, p, other)
                    return
            except TacticFailed:
                pass
            reasons = []
            for first, second in ((c.left, c.right), (c.right, c.left)):
                try:
                    with self.s.attempt():
                        show, use = self.apply(g, "dC", p, first,
                                               labels=[f"dbx: {_short(first)}", ""])
                        self._dbx(show, p, other)
                        (h,) = self.apply(use, "box_and", p)
                        a, b = self.apply(h, "andR", p, labels=[_short(c.left), _short(c.right)])
                        done, todo = (a, b) if first == c.left else (b, a)
                        (w,) = self.apply(done, "dW", p, labels=["in the domain"])
                        self.close_qe([w])
                        self._dbx(todo, p, other)
                        return
                except TacticFailed as exc:
                    reasons.append(str(exc))
            raise TacticFailed("dbx on a conjunction: " + "; ".join(reasons))
        self._dbx_atom(g, p, other)

    def _dbx_atom(self, g: int, p: int, other) -> None:
        from dl.arith import sympy_bridge
        from dl.syntax import Divide, Number
        from dl.tactics.ode_radical import known_equations, quotient_modulo
        f = self.s.sequent(g).at(p)
        if not (isinstance(f, Box) and isinstance(f.program, ODE) and isinstance(f.body, Cmp)):
            raise TacticFailed("dbx needs [x'=f&Q] p~q")
        c = f.body
        if other:
            cofs = [self.term(other[0], g)]
        else:
            diff = Minus(c.left, c.right) if c.op in ("=", ">=", ">") else Minus(c.right, c.left)
            cof = sympy_bridge.darboux_cofactor(diff, f.program)
            cofs = [cof] if cof is not None else []
            # the quotient modulo the equations of the domain and of the constant context, as
            # KeYmaera X's domQuoRem (p' = g·p + r there, the premise then needs r ≥ 0 / = 0)
            modulo = quotient_modulo(diff, f.program, known_equations(self.s, g, p))
            if modulo is not None and modulo not in cofs:
                cofs.append(modulo)
            if cof is None and c.op != "=":
                # an inequality, as KeYmaera X: the quotient of p' by p (p' = g·p + r,
                # the premise p' ≥ g·p then asks r ≥ 0), else g = 0 (p' ≥ 0)
                quotient = sympy_bridge.darboux_quotient(diff, f.program)
                cofs += [q for q in (quotient, Number(0)) if q is not None and q not in cofs]
            if not cofs:
                raise TacticFailed("no Darboux cofactor found")
        reasons = []
        for cof in cofs:
            try:
                with self.s.attempt():
                    if isinstance(cof, Divide) and self._changes(cof.right, f.program):
                        # a rational cofactor g/h: KeYmaera X's dbx takes it when h ≠ 0 along
                        # the ODE; our kernel's dbx_rational asks h > 0 on the domain
                        premises = self.apply(g, "dbx_rational", p, cof.left, cof.right,
                                              labels=["dbx init", "denominator positive",
                                                      "Darboux step"])
                    else:
                        premises = self.apply(g, "dbx", p, cof, labels=["dbx init", "Darboux step"])
                    self.close_qe(list(premises))
                    return
            except TacticFailed as exc:
                reasons.append(f"cofactor {pretty(cof)}: {exc}")
        raise TacticFailed("; ".join(reasons))

    @staticmethod
    def _changes(t, ode) -> bool:
        from dl.semantics import free_vars
        return bool(free_vars(t) & set(ode.variables))

    def t_dRI(self, node: Call, g: int) -> list[int]:
        """``dRI(pos)``: ``[x'=f&Q]p=q`` by the kernel's dRI with the rank and cofactors of
        p−q (:mod:`dl.tactics.ode_radical`), modulo the known equations."""
        def run(p):
            from dl.tactics.ode_radical import (
                by_dRI, normalized_postcondition, split_constant_conjuncts,
            )
            f = self.s.sequent(g).at(p)
            if not (isinstance(f, Box) and isinstance(f.program, ODE)):
                raise TacticFailed(f"position {p} holds {f}, not [x'=f&Q]P")
            h = split_constant_conjuncts(self.s, g, p)
            h = normalized_postcondition(self.s, h, p)
            if not by_dRI(self.s, h, p):
                raise TacticFailed("dRI: no rank found (an equation with a polynomial rank "
                                   f"of at most {_max_rank()} is needed)")
            return []
        return self.at_some(node, g, run, "R")

    def t_barrier(self, node: Call, g: int) -> list[int]:
        def run(p):
            from dl.tactics.ode_radical import normalized_postcondition, split_constant_conjuncts
            h = split_constant_conjuncts(self.s, g, p)      # KeYmaera X keeps u1 = -1 in x>0 & u1 = -1
            h = normalized_postcondition(self.s, h, p)
            init, step = self.apply(h, "barrier", p, labels=["barrier init", "barrier step"])
            self.close_qe([init, step])
            return []
        return self.at_some(node, g, run, "R")

    def t_dG(self, node: Call, g: int) -> list[int]:
        other, _ = self.split_args(node)
        if len(other) == 4 and all(isinstance(o, StrArg) for o in other):
            # KeYmaera X 4's dG("y", "a", "b", "R", pos): the ghost y'=a*y+b, postcondition R,
            # a and b as written (no sympy round trip, which cannot give back (g/p)^(1/2))
            y = other[0].text.strip()
            if not y.isidentifier():
                raise TacticFailed(f"dG: the ghost {other[0]} is not a variable name")
            a, b = self._parse(other[1], g, "term"), self._parse(other[2], g, "term")
            other = [other[0], other[3]]
        else:
            if not other or len(other) > 2:
                raise TacticFailed('dG takes "{y\'=a*y+b}", an optional postcondition and a '
                                   'position')
            text = other[0].text.strip() if isinstance(other[0], StrArg) else ""
            if not text.startswith("{"):
                text = "{" + text + "}"
            prog = self._parse(StrArg(text, other[0].line, other[0].col), g, "program")
            if not isinstance(prog, ODE) or len(prog.equations) != 1:
                raise TacticFailed(f"dG needs one ghost equation y'=a*y+b, got {other[0]}")
            y, rhs = prog.equations[0]
            a, b = _linear_in(rhs, y)

        def run(p):
            f = self.s.sequent(g).at(p)
            post = self.formula(other[1], g) if len(other) == 2 else None
            (h,) = self.apply(g, "dG", p, y, a, b)
            if post is None or not isinstance(f, Box) or post == f.body:
                return [h]
            # a new postcondition R (about the ghost too): ∃y [x'=f,y'=g]R implies the goal
            # when R → P is valid — contextual monotonicity under ∃y and the box, its
            # premise proved by arithmetic with no context (KeYmaera X proves P ↔ ∃y R)
            main, side = self.apply(h, "CMon", p, (0, 1), post,
                                    labels=["", f"dG: {_short(post)} implies {_short(f.body)}"])
            # R in the antecedent: a divisor of P that R says is nonzero is then guarded
            (side,) = self.apply(side, "implyR", 1)
            self.close_qe([side])
            return [main]
        return self.at_some(node, g, run, "R")

    def t_ODE(self, node: Call, g: int) -> list[int]:
        from dl.tactics.auto import prove_ode

        def run(p):
            f = self.s.sequent(g).at(p)
            if not (isinstance(f, Box) and isinstance(f.program, ODE)):
                # lenient (as with `;`): where our propositional steps ordered the succedent
                # differently from KeYmaera X's, the one ODE on the right is meant
                odes = [i + 1 for i, h in enumerate(self.s.sequent(g).succ)
                        if isinstance(h, Box) and isinstance(h.program, ODE)]
                if p < 0 or len(odes) != 1:
                    raise TacticFailed(f"position {p} holds {f}, not [x'=f&Q]P")
                p = odes[0]
            # ODE closes the goal: the constant conjuncts of the context (b=2*s inside
            # (…) & b=2*s) split off first reach every derivative premise, as in KeYmaera X
            h = self._split_constant_conjuncts(g, p)
            before = set(self.s.goals()) - {h}
            prove_ode(self.s, h, p)
            left = self.descendants(before)
            if left:
                raise TacticFailed("could not prove the ODE property: "
                                   + self.s.notes.get(left[0], "not proved"))
            return []
        return self.at_some(node, g, run, "R")

    def t_MR(self, node: Call, g: int) -> list[int]:
        """``MR("Q", pos)``: monotonicity, ``[a]P`` from ``[a]Q`` and ``Q ⊢ P`` (in that order,
        as in KeYmaera X)."""
        other, _ = self.split_args(node)
        if len(other) != 1:
            raise TacticFailed("MR takes a formula and a position")
        q = self.formula(other[0], g)

        def run(p):
            # on a game the context-free rule (the second premise is Q ⊢ P alone)
            rule = "game_monotone" if mentions_dual(self.s.sequent(g).at(p)) else "monotone"
            box_q, q_implies_p = self.apply(g, rule, p, q, labels=[f"MR {_short(q)}", f"{_short(q)} implies"],
                                            kx=["Use Q->P", "Show [a]Q"])   # KeYmaera X's labels, in its order
            if rule == "monotone":
                q_implies_p = self._constants_as_one(q_implies_p, q)
            return [box_q, q_implies_p]
        return self.at_some(node, g, run, "R")

    def _constants_as_one(self, g: int, q) -> int:
        """KeYmaera X's MR cuts ``[a](c1 ∧ … ∧ cn ∧ Q)`` with the constant facts ci, so its
        ``Q ⊢ P`` premise holds ``c1 ∧ … ∧ cn`` at -1 and Q at -2 (``andL(-1)`` on the cut):
        ours keeps the ci apart, so join them (cut the conjunction, proved by ∧R and id from
        the ci, which are then hidden) and number the goal as KeYmaera X does."""
        from dl.syntax import conj
        ante, succ = self.kx_sequent(g)
        facts = [f for f in ante if f != q]
        if len(facts) < 2 or q not in ante:
            return g
        both = conj(facts)
        show, use = self.s.apply(g, "cut", both, labels=["constant facts joined", ""])
        work = [show]
        while work:
            h = work.pop()
            seq = self.s.sequent(h)
            f = seq.succ[-1]
            if f in seq.ante:
                self.s.apply(h, "close", -(seq.ante.index(f) + 1), len(seq.succ))
            else:
                work += self.s.apply(h, "andR", len(seq.succ))
        seq = self.s.sequent(use)
        keep = tuple(-(i + 1) for i, f in enumerate(seq.ante) if f not in facts or f == both)
        (h,) = self.s.apply(use, "weaken", keep, tuple(range(1, len(seq.succ) + 1)))
        self.kx_order[h] = ((both, q), succ)
        if g in self.kx_label:
            self.kx_label[h] = self.kx_label[g]
        return h

    def t_existsRmon(self, node: Call, g: int) -> list[int]:
        """``existsRmon("R", pos)``: ``Γ ⊢ ∃x P, Δ`` from ``Γ ⊢ ∃x R, Δ`` (Use) and
        ``Γ, R(x) ⊢ P(x), Δ`` (Show, the context's x renamed to x_0 as KeYmaera X's) —
        ``cut ∃x R``, then ∃L (KeYmaera X's names) and ∃R with x itself; where x is bound
        inside P (a ghost's ODE), Show is ``R ⊢ P`` with no context (CMon under ∃)."""
        from dl.tactics.bellerophon.kx_naming import skolemize_as_kx
        other, _ = self.split_args(node)
        if len(other) != 1:
            raise TacticFailed("existsRmon takes a formula and a position")
        r = self.formula(other[0], g)

        def by_monotonicity(p):
            # x bound inside P (a ghost's ODE): CMon under ∃, R ⊢ P with no context
            main, side = self.apply(g, "CMon", p, (0,), r, labels=["Use", "Show"], kx=["Use", "Show"])
            (h,) = self.apply(side, "implyR", 1)
            self.kx_label[h] = "Show"
            return [main, h]

        def run(p):
            try:
                with self.s.attempt():
                    return keeping_context(p)
            except TacticFailed:
                return by_monotonicity(p)

        def keeping_context(p):
            f = self.s.sequent(g).at(p)
            if p < 0 or not isinstance(f, Exists):
                raise TacticFailed(f"position {p} holds no existential quantifier")
            c = Exists(f.names, r)
            before = self.kx_sequent(g)
            show, use = self.apply(g, "cut", c, labels=["Use", "Show"])
            (main,) = self.apply(show, "hide", self.s.sequent(show).succ.index(f) + 1)
            ante, succ = before
            i = succ.index(f)
            self.kx_order[main] = (ante, succ[:i] + (c,) + succ[i + 1:])
            h = use
            at = self.s.sequent(h).succ.index(f) + 1  # ∃L keeps the succedent's order
            for _ in f.names:                         # one variable at a time, as KeYmaera X
                seq = self.s.sequent(h)
                here = -(len(seq.ante) - [type(x) for x in reversed(seq.ante)].index(Exists))
                (h,) = skolemize_as_kx(self, h, here)
            for x in f.names:
                (h,) = self.apply(h, "existsR", at, Var(x))
            self.kx_label[main], self.kx_label[h] = "Use", "Show"
            return [main, h]
        return self.at_some(node, g, run, "R")

    def t_propClose(self, node: Call, g: int) -> list[int]:
        """``propClose``: propositional reasoning that must close the goal."""
        left = self.t_prop(node, g)
        if left:
            raise TacticFailed("propositional reasoning does not close the goal")
        return []

    def t_label(self, node: Call, g: int) -> list[int]:
        """``label("name")``: KeYmaera X's name for the goal, for a later ``<("name": …)``; no
        proof step."""
        other, _ = self.split_args(node)
        if len(other) != 1 or not isinstance(other[0], StrArg):
            raise TacticFailed("label takes one name")
        self.kx_label[g] = other[0].text
        return [g]

    def t_noop(self, node: Call, g: int) -> list[int]:
        """Tactics that change nothing here: ``expand``/``expandAllDefs`` (definitions are
        expanded when the entry is read; what the tactic expanded is remembered, for
        :meth:`t_chase`), ``useSolver``, ``print``."""
        if node.name in ("expand", "expandAllDefs", "expandAll"):
            names = {a.text.strip() for a in node.args if isinstance(a, StrArg)}
            self.expanded_names = getattr(self, "expanded_names", set()) | (names or {"*"})
        return [g]

    def t_derive(self, node: Call, g: int) -> list[int]:
        """``derive``/``Dassignb`` after ``dIRule``: our dI premise already has the derivative
        with the ODE plugged in, so there is nothing left to do — unless a differential symbol
        is still there, which we cannot rewrite."""
        from dl.semantics import mentions_differential
        seq = self.s.sequent(g)
        if any(mentions_differential(f) for f in seq.ante + seq.succ):
            raise self.unsupported(node, "differential symbols outside a dI step")
        return [g]

    def t_chase(self, node: Call, g: int) -> list[int]:
        """``chase(pos)``: execute the program at pos (;, ?, :=, :*, ∪, on boxes and diamonds)
        as far as it goes without splitting the goal, and go on into what each step leaves,
        as KeYmaera X does (:func:`~dl.tactics.bellerophon.subpositions.chase_top`).  A
        program that is an archive's ``HP`` definition not yet ``expand``-ed is, as for
        KeYmaera X, a program constant: chase steps over it into its postcondition."""
        from dl.tactics.bellerophon.subpositions import chase_at, chase_top, modal_paths
        constants = self._program_constants()

        def run(p):
            f = self.s.sequent(g).at(p)
            if isinstance(f, (Box, Diamond)):
                return [chase_top(self, g, p, constants)]
            # chaseAt on a formula with modalities inside (KeYmaera X's chaseAt goes into
            # quantifiers and connectives): each outermost modality is chased where it stands
            paths = list(modal_paths(f)) if node.name == "chaseAt" else []
            if not paths:
                raise TacticFailed(f"position {p} holds {f}, not a box or a diamond")
            h = g
            for path in paths:          # disjoint sub-trees: a rewrite leaves the others' paths
                h = chase_at(self, h, p, path, constants)
            return [h]
        return self.at_some(node, g, run, "RL")

    def _program_constants(self) -> set:
        """The expanded bodies of the entry's ``HP`` definitions that the tactic has not
        ``expand``-ed yet (KeYmaera X's program constants)."""
        if self.entry is None:
            return set()
        from dl.parse import expand
        defs = self.entry.all_definitions()
        done = getattr(self, "expanded_names", set())
        if "*" in done:
            return set()
        cache = self.__dict__.setdefault("_constants_cache", {})
        key = frozenset(done)
        if key in cache:
            return cache[key]
        out = cache[key] = set()
        for d in tuple(self.entry.shared) + tuple(self.entry.definitions):
            if getattr(d, "kind", None) == "program" and d.body is not None and d.name not in done:
                try:
                    out.add(expand(d.body, defs))
                except Exception:           # a body that does not expand is no constant here
                    continue
        return out

    def t_solve(self, node: Call, g: int) -> list[int]:
        from dl.tactics.auto import solve
        from dl.tactics.bellerophon.tactics_axioms import solve_diamond, solve_in_antecedent

        def run(p):
            f = self.s.sequent(g).at(p)
            if p > 0 and isinstance(f, Diamond) and isinstance(f.program, ODE):
                return solve_diamond(self, g, p)
            if not (isinstance(f, Box) and isinstance(f.program, ODE)):
                raise TacticFailed(f"position {p} holds {f}, not [x'=f&Q]P")
            if p < 0:
                return solve_in_antecedent(self, g, p)
            before = set(self.s.goals()) - {g}
            solve(self.s, g, p)
            return self.descendants(before)
        return self.at_some(node, g, run, "R")


def _conj_list(f) -> list:
    return _conj_list(f.left) + _conj_list(f.right) if isinstance(f, And) else [f]


def _short(f, limit: int = 40) -> str:
    text = pretty(f)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _modalities(f):
    """The boxes and diamonds in ``f`` (outermost first)."""
    from dl.syntax import Expr
    if isinstance(f, (Box, Diamond)):
        yield f
    for name in getattr(type(f), "__match_args__", ()):
        v = getattr(f, name)
        for u in (v if isinstance(v, tuple) else (v,)):
            if isinstance(u, Expr):
                yield from _modalities(u)


def _linear_in(rhs: Term, y: str) -> tuple[Term, Term]:
    """``rhs`` as ``a*y + b`` with a, b free of y: as written where it has that shape
    (``x/2*z`` is ``a = x/2``, ``b = 0``, as KeYmaera X reads it, so a later locator finds
    the ghost's equation as printed), else by expanding it."""
    import sympy
    from dl.semantics import free_vars
    from dl.syntax import Number, Plus, Times
    ghost = Var(y)
    match rhs:
        case Times(a, v) if v == ghost and y not in free_vars(a):
            return a, Number(0)
        case Plus(Times(a, v), b) if v == ghost and y not in free_vars(a) | free_vars(b):
            return a, b
    from dl.arith import sympy_bridge
    try:
        e = sympy.expand(sympy_bridge.to_sympy(rhs))
        ys = sympy.Symbol(y, real=True)
        a = sympy.diff(e, ys)
        b = sympy.expand(e - a * ys)
        if ys in a.free_symbols or ys in b.free_symbols:
            raise TacticFailed(f"dG: {pretty(rhs)} is not linear in {y}")
        return sympy_bridge.from_sympy(sympy.simplify(a)), sympy_bridge.from_sympy(b)
    except (sympy_bridge.NotPolynomial, TypeError, ValueError) as exc:
        raise TacticFailed(f"dG: cannot read {pretty(rhs)} as a*{y}+b: {exc}") from None


def _prop_step(it: "Interpreter", g: int):
    """One propositional step on g (or None if nothing applies)."""
    seq = it.s.sequent(g)
    for i, a in enumerate(seq.ante):
        for j, b in enumerate(seq.succ):
            if a == b:
                return it.apply(g, "close", -(i + 1), j + 1)
    for j, b in enumerate(seq.succ):
        if isinstance(b, TrueF):
            return it.apply(g, "close_true", j + 1)
    for i, a in enumerate(seq.ante):
        if isinstance(a, FalseF):
            return it.apply(g, "close_false", -(i + 1))
    rules_l = ((And, "andL"), (Not, "notL"), (Or, "orL"), (Imply, "implyL"), (Equiv, "equivL"))
    rules_r = ((Imply, "implyR"), (Not, "notR"), (Or, "orR"), (And, "andR"), (Equiv, "equivR"))
    for kinds, side in ((rules_l[:2], "L"), (rules_r[:3], "R"), (rules_l[2:], "L"), (rules_r[3:], "R")):
        fs = seq.ante if side == "L" else seq.succ
        for i, f in enumerate(fs):
            for kind, rule in kinds:
                if isinstance(f, kind):
                    return it.apply(g, rule, -(i + 1) if side == "L" else i + 1)
    return None


def _max_rank() -> int:
    from dl.tactics.ode_radical import MAX_RANK
    return MAX_RANK


def _closes_at_once(it: "Interpreter", g: int) -> bool:
    """Close g by one closing step (id, closeTrue, closeFalse) if one applies."""
    seq = it.s.sequent(g)
    for i, a in enumerate(seq.ante):
        if isinstance(a, FalseF):
            it.apply(g, "close_false", -(i + 1))
            return True
        if a in seq.succ:
            it.apply(g, "close", -(i + 1), seq.succ.index(a) + 1)
            return True
    for j, b in enumerate(seq.succ):
        if isinstance(b, TrueF):
            it.apply(g, "close_true", j + 1)
            return True
    # a conjunction whose conjuncts are all facts (the invariant, split in the antecedent)
    for j, b in enumerate(seq.succ):
        if isinstance(b, And) and all(c in seq.ante for c in _conj_list(b)):
            work = [g]
            while work:
                h = work.pop()
                f = it.s.sequent(h).succ[j]
                if isinstance(f, And):
                    work += it.apply(h, "andR", j + 1)
                else:
                    it.apply(h, "close", -(it.s.sequent(h).ante.index(f) + 1), j + 1)
            return True
    return False


def _unfold_step(it: "Interpreter", g: int, normalize: bool = False):
    """One step of unfolding program structure and non-branching propositional structure;
    as KeYmaera X's ``unfold``, a conjunction with programs on the right is split too, and
    ``normalize`` also splits a disjunction or implication with programs on the left."""
    from dl.semantics import is_first_order
    seq = it.s.sequent(g)
    if normalize:
        for i, f in enumerate(seq.ante):
            if isinstance(f, (Or, Imply)) and not is_first_order(f):
                return it.apply(g, "orL" if isinstance(f, Or) else "implyL", -(i + 1))
    for i, f in enumerate(seq.ante):
        if isinstance(f, And):
            return it.apply(g, "andL", -(i + 1))
        if isinstance(f, Exists):
            from dl.tactics.bellerophon.kx_naming import skolemize_as_kx
            return skolemize_as_kx(it, g, -(i + 1))
        if isinstance(f, Not) and not is_first_order(f):   # KeYmaera X keeps !(a<b) as it is
            return it.apply(g, "notL", -(i + 1))
    constants = it._program_constants() if hasattr(it, "_program_constants") else set()
    for i, f in enumerate(seq.succ):
        p = i + 1
        if isinstance(f, Box) and f.program in constants:
            continue                  # a program constant (an HP not expanded): as KeYmaera X
        if isinstance(f, Imply):
            return it.apply(g, "implyR", p)
        if isinstance(f, Not) and not is_first_order(f):
            return it.apply(g, "notR", p)
        if isinstance(f, Or):
            return it.apply(g, "orR", p)
        if isinstance(f, And) and not is_first_order(f):
            return it.apply(g, "andR", p)
        if isinstance(f, Forall):
            from dl.tactics.bellerophon.kx_naming import skolemize_as_kx
            return skolemize_as_kx(it, g, p)
        if isinstance(f, Box):
            a = f.program
            if isinstance(a, Compose):
                return it.apply(g, "composeb", p)
            if isinstance(a, Choice):
                (h,) = it.apply(g, "choiceb", p)
                return it.apply(h, "andR", p)
            if isinstance(a, Test):
                return it.apply(g, "testb", p)
            if isinstance(a, AssignAny):
                return it.apply(g, "randomb", p)
            if isinstance(a, Assign):
                try:
                    with it.s.attempt():
                        return it.apply(g, "assignb", p)
                except TacticFailed:
                    return it.apply(g, "assignb_eq", p)
        if isinstance(f, Diamond) and isinstance(f.program, (Compose, AssignAny, Assign, Test)):
            # <a;b>, <x:=*> (∃x, as KeYmaera X's unfold leaves it), <x:=θ> where substitutable,
            # <?Q>P (Q ∧ P, then split as any conjunction with programs)
            rule = {Compose: "composed", AssignAny: "randomd", Assign: "assignd",
                    Test: "testd"}[type(f.program)]
            try:
                with it.s.attempt():
                    return it.apply(g, rule, p)
            except TacticFailed:
                pass
            if isinstance(f.program, Assign):
                # x bound in P (<t:=0;><{t'=1,…}>P): by the box's equation, t = 0 in the
                # antecedent (the old t renamed), as auto's diamond step does
                from types import SimpleNamespace
                from dl.tactics.games import assign_by_equation
                try:
                    with it.s.attempt():
                        return assign_by_equation(SimpleNamespace(apply=it.apply, sequent=it.s.sequent), g, p)
                except TacticFailed:
                    pass
    return None


# name -> (kernel rule, side searched when no position is given)
_SIMPLE = {
    "implyR": ("implyR", "R"), "implyL": ("implyL", "L"), "andL": ("andL", "L"),
    "andR": ("andR", "R"), "orL": ("orL", "L"), "orR": ("orR", "R"), "notL": ("notL", "L"),
    "notR": ("notR", "R"), "equivL": ("equivL", "L"), "equivR": ("equivR", "R"),
    "allR": ("allR", "R"), "existsL": ("existsL", "L"), "composeb": ("composeb", "RL"),
    "choiceb": ("choiceb", "RL"), "testb": ("testb", "RL"), "randomb": ("randomb", "RL"),
    "assignEquality": ("assignb_eq", "RL"), "dW": ("dW", "R"), "boxAnd": ("box_and", "RL"),
    "assignbeq": ("assignb_forall", "RL"),      # the axiom [x:=e]P <-> \forall x (x=e -> P)
    "diamondOr": ("diamond_or", "RL"),
    "V": ("vacuous", "R"), "GV": ("godel", "R"), "diamond": ("diamond", "RL"),
    "dWplus": ("dW", "R"),          # KeYmaera X's dW keeping the context: ours does already
}

_TACTICS: dict[str, tuple[str, str]] = {name: ("t_rule", side) for name, (_, side) in _SIMPLE.items()}
_TACTICS.update({
    "hideL": ("t_hide", "L"), "hideR": ("t_hide", "R"), "hide": ("t_hide", "RL"),
    "assignb": ("t_assignb", "RL"),
    "allL": ("t_quant_inst", "L"), "existsR": ("t_quant_inst", "R"),
    "cut": ("t_cut", ""), "discreteGhost": ("t_ghost", ""),
    "id": ("t_id", ""), "closeId": ("t_id", ""), "close": ("t_id", ""),
    "closeTrue": ("t_close_const", "R"), "closeFalse": ("t_close_const", "L"),
    "QE": ("t_qe", ""), "RCF": ("t_qe", ""), "smartQE": ("t_qe", ""),
    "prop": ("t_prop", ""), "unfold": ("t_unfold", ""), "normalize": ("t_unfold", ""),
    "auto": ("t_auto", ""), "master": ("t_auto", ""), "autoClose": ("t_auto", ""),
    "loop": ("t_loop", "R"), "loopRule": ("t_loopRule", "R"),
    "con": ("t_con", "R"),
    "dC": ("t_dC", "R"), "diffInvariant": ("t_dC", "R"),
    "dI": ("t_dI", "R"), "dIRule": ("t_dIRule", "R"),
    "dbx": ("t_dbx", "R"), "barrier": ("t_barrier", "R"),
    "dG": ("t_dG", "R"), "ODE": ("t_ODE", "R"), "solve": ("t_solve", "R"),
    "done": ("t_done", ""),
    "MR": ("t_MR", "R"), "solveEnd": ("t_solve", "R"), "dIClose": ("t_dI", "R"),
    "expand": ("t_noop", ""), "expandAllDefs": ("t_noop", ""), "useSolver": ("t_noop", ""),
    "print": ("t_noop", ""), "derive": ("t_derive", ""), "Dassignb": ("t_derive", ""),
    "chase": ("t_chase", "RL"), "propClose": ("t_propClose", ""),
    "existsRmon": ("t_existsRmon", "R"),
    "label": ("t_label", ""),
    # KeYmaera X's placeholders (Idioms.todo, MiscTactics.pending): no step, the goal stays open
    "todo": ("t_nil", ""), "pending": ("t_nil", ""),
})
_TACTICS.update(KX5_TACTICS)
_TACTICS.update(AXIOM_TACTICS)
# the diamond axioms and iterated as the kernel's game rules (sound for systems and games
# alike) rather than derived by duality from the box rules (tactics_axioms' DIAMOND_RULES)
_TACTICS.update(GAME_TACTICS)
_TACTICS.update(STABILITY_TACTICS)      # stability*/attractivity* (CLF, StateMLF, TimeMLF)
_TACTICS.update({
    "closeT": ("t_close_const", "R"),           # KeYmaera X 5's name of closeTrue
    "ODEinv": ("t_ODE", "R"),                    # an ODE invariance proof, our way
    "dRI": ("t_dRI", "R"),                       # differential radical invariant of p=q
    "chaseAt": ("t_chase", "RL"),                # chase at a (sub-)position, our chase
})
