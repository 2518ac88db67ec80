"""Positions as KeYmaera X numbers them.

KeYmaera X's propositional rules remove the formula they take apart and append the results at
the end of each side; ours rewrite in place.  The interpreter keeps, per goal, the order
KeYmaera X would have (:func:`kx_update`), so that ``implyR(1); andL(-1); ...`` names the
formulas the author meant.  Only the numbering depends on it, never a proof step.
"""
from __future__ import annotations

#: KeYmaera X's rules that remove the formula and append their results at the end of each
#: side (``Sequent.updated(pos, Sequent)`` in its core); every other rule rewrites in place
GLUE_RULES = frozenset({"notL", "notR", "andL", "orR", "implyR", "equivR"})


def kx_update(before: tuple[tuple, tuple], after, glue: bool) -> tuple[tuple, tuple]:
    """The new KeYmaera X order of a premise: formulas gone are dropped, new ones appended in
    our order — except a one-for-one rewrite on a side by an in-place rule."""
    out = []
    for old, new in ((before[0], after.ante), (before[1], after.succ)):
        rest = list(new)
        kept = []
        removed = []
        for f in old:
            if f in rest:
                rest.remove(f)
                kept.append(f)
            else:
                removed.append(f)
                kept.append(None)
        if not glue and len(removed) == 1 and len(rest) == 1:
            kept = [rest[0] if f is None else f for f in kept]
            rest = []
        out.append(tuple(f for f in kept if f is not None) + tuple(rest))
    return out[0], out[1]


def map_children(e, fn):
    """``e`` with ``fn`` applied to each of its sub-expressions (inside tuples too, an ODE's
    equations), rebuilt only where one changed; a leaf, or what is no syntax, as it is."""
    from dl.syntax import Expr
    fields = getattr(type(e), "__match_args__", None)
    if not isinstance(e, Expr) or not fields:
        return e

    def conv(v):
        if isinstance(v, Expr):
            return fn(v)
        if isinstance(v, tuple):
            return tuple(conv(u) for u in v)
        return v
    old = [getattr(e, f) for f in fields]
    new = [conv(v) for v in old]
    if all(a is b for a, b in zip(new, old)):
        return e
    return type(e)(*new)


def kx_normal(e):
    """``e`` with ``(-a)*b`` written ``-(a*b)`` (and ``(-a)/b`` as ``-(a/b)``) everywhere:
    KeYmaera X reads ``-a*b`` as ``-(a*b)``, our parser as ``(-a)*b`` — the same number, a
    different tree; and ``{a;b};c`` as ``a;{b;c}`` (KeYmaera X prints the grouping of a
    problem's sequence as it was built, the same program).  Used only to compare a
    locator's formula with the sequent's (both normalised), never to change a formula of a
    proof."""
    from dl.syntax import Compose, Divide, Neg, Times
    out = map_children(e, kx_normal)
    if isinstance(out, (Times, Divide)) and isinstance(out.left, Neg):
        return Neg(kx_normal(type(out)(out.left.arg, out.right)))
    if isinstance(out, Compose) and isinstance(out.first, Compose):
        return kx_normal(Compose(out.first.first, Compose(out.first.second, out.second)))
    return out


def kx_chase_normal(e):
    """``e`` with every ``[a;b]P`` written ``[a][b]P`` and every ``[x:=θ]P`` written
    ``∀x (x=θ → P)``, everywhere (under quantifiers too), then :func:`kx_normal`: KeYmaera X's
    tactics leave a box deep in a formula chased where ours leave it whole (``∃T (… [t:=0;
    sys]P)`` recorded as ``∃T (… ∀t (t=0 → [sys]P))``).  Like :func:`kx_normal`, used only to
    find which formula a locator names, never to change a formula of a proof."""
    return kx_normal(_chased(e))


def _chased(e):
    from dl.syntax import Assign, Box, Cmp, Compose, Forall, Imply, Var
    if isinstance(e, Box) and isinstance(e.program, Compose):
        return _chased(Box(e.program.first, Box(e.program.second, e.body)))
    if isinstance(e, Box) and isinstance(e.program, Assign):
        a = e.program
        return Forall((a.name,), Imply(Cmp("=", Var(a.name), a.term), _chased(e.body)))
    return map_children(e, _chased)


def renames_to(pattern, e, mapping: dict | None = None) -> bool:
    """Whether ``e`` is ``pattern`` up to a one-to-one renaming of its variables (``x`` read
    as ``x_0``): KeYmaera X's ``'L~="f"`` unifies, and its unifier renames variables, so a
    search written before a skolemization renamed the context (``xo`` to ``xo_0``) still finds
    the fact.  Used only to find which formula a search names, never to change one."""
    from dl.syntax import Expr, Var
    mapping = {} if mapping is None else mapping
    if isinstance(pattern, Var) and isinstance(e, Var):
        if pattern.name in mapping:
            return mapping[pattern.name] == e.name
        if e.name in mapping.values():
            return False
        mapping[pattern.name] = e.name
        return True
    if type(pattern) is not type(e):
        return False
    if not isinstance(pattern, Expr):
        if isinstance(pattern, tuple):
            return len(pattern) == len(e) and all(renames_to(a, b, mapping) for a, b in zip(pattern, e))
        return pattern == e
    fields = getattr(type(pattern), "__match_args__", ())
    return all(renames_to(getattr(pattern, f), getattr(e, f), mapping) for f in fields)
