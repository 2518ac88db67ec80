"""The model's own ``Definitions`` as abbreviations: an expanded definition is shown folded
back into its name, as the student wrote it (``safe(x)`` rather than ``x ≥ 0 ∧ …``), as
KeYmaera X's UI shows abbreviations.

The kernel only ever sees the expanded Problem (definitions are expanded by uniform
substitution before anything is proved); this module only changes how a page *draws* a
formula: a sub-expression is folded when it is exactly a definition's body with its parameters
instantiated, the same instance at every occurrence of a parameter.
"""
from __future__ import annotations

from dl.syntax import Apply, Expr, Formula, PredApply, Program, ProgramSymbol, Term, Var


class Folder:
    """``fold(e)``: the application a sub-expression ``e`` is an instance of, or None."""

    def __init__(self, definitions):
        self.defs = []
        for d in definitions:
            if d.body is None or d.kind == "const" and not d.params and isinstance(d.body, Term):
                # a defined constant (Real c = 10;) is left out: every 10 of the model would
                # read as c, also where the student wrote 10
                continue
            self.defs.append(d)
        # each body as the expanded model has it: the definitions it uses expanded too
        by_name = {d.name: d for d in self.defs}
        self.patterns = [(d, _expand(d.body, by_name, 0)) for d in self.defs]
        self._memo: dict = {}

    def __bool__(self) -> bool:
        return bool(self.defs)

    def fold(self, e):
        if not self.defs or not isinstance(e, Expr):
            return None
        hit = self._memo.get(id(e))
        if hit is not None and hit[0] is e:
            return hit[1]
        out = None
        for d, body in self.patterns:
            if type(body) is not type(e):
                continue
            binding: dict = {}
            if _match(body, e, set(d.params), binding):
                args = tuple(binding.get(p, Var(p)) for p in d.params)
                if isinstance(e, Formula):
                    out = PredApply(d.name, args)
                elif isinstance(e, Program):
                    out = ProgramSymbol(d.name)
                else:
                    out = Apply(d.name, args)
                break
        self._memo[id(e)] = (e, out)
        return out


def _match(pattern, e, params: set, binding: dict) -> bool:
    """``e`` is ``pattern`` with its parameters replaced (consistently) by terms."""
    work = [(pattern, e)]
    while work:
        p, x = work.pop()
        if type(p) is Var and p.name in params:
            if not isinstance(x, Term):
                return False
            seen = binding.get(p.name)
            if seen is None:
                binding[p.name] = x
            elif seen != x:
                return False
            continue
        if type(p) is not type(x):
            return False
        if p is x:
            continue
        for name in p._fields:
            a, b = getattr(p, name), getattr(x, name)
            if isinstance(a, Expr):
                work.append((a, b))
            elif isinstance(a, tuple):
                if not isinstance(b, tuple) or len(a) != len(b):
                    return False
                for u, v in zip(a, b):
                    if isinstance(u, tuple):        # ODE equations (name, term)
                        if not isinstance(v, tuple) or len(u) != len(v) or u[0] != v[0]:
                            return False
                        work.append((u[1], v[1]))
                    elif isinstance(u, Expr):
                        work.append((u, v))
                    elif u != v:
                        return False
            elif a != b:
                return False
    return True


def _expand(e, defs: dict, depth: int):
    """``e`` with every use of a definition of ``defs`` replaced by its (expanded) body."""
    if depth > 50 or not isinstance(e, Expr):
        return e
    if type(e) in (Apply, PredApply, ProgramSymbol) and e.name in defs:
        d = defs[e.name]
        args = getattr(e, "args", ())
        body = _expand(d.body, defs, depth + 1)
        return _substitute(body, dict(zip(d.params, (_expand(a, defs, depth) for a in args))))
    return _rebuild(e, lambda x: _expand(x, defs, depth))


def _substitute(e, mapping: dict):
    if not mapping or not isinstance(e, Expr):
        return e
    if type(e) is Var and e.name in mapping:
        return mapping[e.name]
    return _rebuild(e, lambda x: _substitute(x, mapping))


def _rebuild(e, f):
    """``e`` with ``f`` applied to each child expression (ODE equations included)."""
    changed, values = False, []
    for name in e._fields:
        v = getattr(e, name)
        if isinstance(v, Expr):
            w = f(v)
        elif isinstance(v, tuple):
            w = tuple((u[0], f(u[1])) if isinstance(u, tuple) else f(u) if isinstance(u, Expr)
                      else u for u in v)
        else:
            w = v
        changed |= w is not v and w != v
        values.append(w)
    return type(e)(*values) if changed else e
