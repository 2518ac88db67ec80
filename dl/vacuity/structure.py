"""Where the vacuity checks look: the precondition, the loops and the ODEs of a Problem.

A Problem ``Pre -> [alpha] Post`` (curried antecedents and several boxes are read as
:func:`dl.sim.simulate.split_problem` reads them) is cut into *sites*:

* a :class:`LoopSite` for each loop ``{D; ODE ...}*`` reached from ``Pre`` through discrete
  steps only (its ``prefix``): ``D`` is the body's leading discrete part (the controller) and
  ``ode`` the ODE right after it, if there is one;
* an :class:`ODESite` for each ODE reached the same way (``prefix`` then the steps before it
  inside its loop's body, if any).

"Discrete" means built from assignments, tests, ``;`` and ``++`` only (no loop, no ODE): such
a program's runs from one state are finitely many choices plus the values of ``x := *``, which
:mod:`dl.vacuity.symbolic` encodes for z3 and re-runs exactly.  A loop or ODE reached only
after another loop or ODE has no site: the checks say so (``not applicable``) instead of
guessing.
"""
from __future__ import annotations

from dl.syntax import (
    And, Assign, AssignAny, Box, Choice, Cmp, Compose, Diamond, Forall, Formula, Imply, Loop,
    Number, ODE, Program, Test, TRUE, Var,
)
from dl.semantics import all_vars, free_vars
from dl.sim.evaluate import Unsupported, check_quantifier_free


class Split:
    __slots__ = ("pre", "program", "post", "variables")

    def __init__(self, pre: Formula, program: Program, post: Formula, variables) -> None:
        self.pre, self.program, self.post, self.variables = pre, program, post, tuple(variables)


def split_problem(f: Formula) -> Split:
    """``Pre -> [alpha] Post`` as its parts, read as the simulator reads it
    (:func:`dl.sim.simulate.split_problem`, without importing numpy): ``Pre1 -> Pre2 -> ...``
    and ``[a][b]`` are joined, a leading ``\\forall`` is read as its body (a witness for
    the free variable is one for the universal statement's instance)."""
    pres: list[Formula] = []
    while True:
        if isinstance(f, Forall):
            f = f.body
        elif isinstance(f, Imply) and not isinstance(f.left, (Box, Diamond)):
            pres.append(f.left)
            f = f.right
        else:
            break
    progs: list[Program] = []
    while isinstance(f, Box):
        progs.append(f.program)
        f = f.body
    if isinstance(f, Diamond):
        raise Unsupported("a diamond modality <a>P")
    pre = TRUE
    for p in reversed(pres):
        pre = p if pre is TRUE else And(p, pre)
    program: Program = progs[0] if progs else Test(TRUE)
    for p in progs[1:]:
        program = Compose(program, p)
    check_quantifier_free(pre)
    names = sorted(n for n in all_vars(pre) | all_vars(program) | all_vars(f)
                   if not n.endswith("'"))
    return Split(pre, program, f, names)


class LoopSite:
    __slots__ = ("loop", "prefix", "controller", "ode", "number", "ode_number")

    def __init__(self, loop: Loop, prefix: tuple[Program, ...], controller: tuple[Program, ...],
                 ode: ODE | None, number: int) -> None:
        self.loop = loop
        self.prefix = prefix            # discrete steps from Pre to the loop
        self.controller = controller    # the body's leading discrete steps
        self.ode = ode                  # the ODE right after them, if any
        self.number = number            # 1, 2, ... in program order
        self.ode_number = None          # the number of its ODE's site, if it has one


class ODESite:
    __slots__ = ("ode", "prefix", "loop", "number")

    def __init__(self, ode: ODE, prefix: tuple[Program, ...], loop: LoopSite | None,
                 number: int) -> None:
        self.ode = ode
        self.prefix = prefix            # discrete steps from Pre to the ODE's start
        self.loop = loop
        self.number = number


def is_discrete(a: Program) -> bool:
    match a:
        case Assign() | AssignAny() | Test():
            return True
        case Compose(p, q) | Choice(p, q):
            return is_discrete(p) and is_discrete(q)
    return False


def flatten(a: Program) -> list[Program]:
    if isinstance(a, Compose):
        return flatten(a.first) + flatten(a.second)
    return [a]


def sites(program: Program) -> tuple[list[LoopSite], list[ODESite], list[str]]:
    """The loop and ODE sites of ``program``, and notes on what could not be placed."""
    loops: list[LoopSite] = []
    odes: list[ODESite] = []
    notes: list[str] = []
    prefix: list[Program] = []
    reachable = True            # every step so far was discrete: the prefix is exact
    for item in flatten(program):
        if is_discrete(item):
            prefix.append(item)
            continue
        if not reachable:
            notes.append("a loop or ODE after another loop or ODE is not checked")
            break
        if isinstance(item, ODE):
            odes.append(ODESite(item, tuple(prefix), None, len(odes) + 1))
        elif isinstance(item, Loop):
            body = flatten(item.body)
            n = 0
            while n < len(body) and is_discrete(body[n]):
                n += 1
            ctrl = tuple(body[:n])
            ode = body[n] if n < len(body) and isinstance(body[n], ODE) else None
            site = LoopSite(item, tuple(prefix), ctrl, ode, len(loops) + 1)
            loops.append(site)
            if ode is not None:
                odes.append(ODESite(ode, tuple(prefix) + ctrl, site, len(odes) + 1))
                site.ode_number = len(odes)
            if any(not is_discrete(b) for b in body[n + (ode is not None):]):
                notes.append(f"loop {site.number}: the part of its body after the controller "
                             f"and {'its ODE' if ode is not None else 'before a loop or ODE'} "
                             f"is not checked")
        else:
            notes.append(f"a {type(item).__name__} holding a loop or an ODE is not checked")
        reachable = False
    return loops, odes, notes


def conjuncts(f: Formula) -> list[Formula]:
    if isinstance(f, And):
        return conjuncts(f.left) + conjuncts(f.right)
    return [f]


def clock(ode: ODE) -> tuple[str, Formula, list[Formula]] | None:
    """``(t, the clock bound t <= T, the other domain atoms)`` when ``ode`` has ``t' = 1``
    and ``t <= T`` (or ``T >= t``, with ``T`` not mentioning an ODE variable) in its domain."""
    evolved = set(ode.variables)
    for x, rhs in ode.equations:
        if rhs != Number(1):
            continue
        parts = conjuncts(ode.domain)
        for i, atom in enumerate(parts):
            if not isinstance(atom, Cmp):
                continue
            bound = None
            if atom.op == "<=" and atom.left == Var(x):
                bound = atom.right
            elif atom.op == ">=" and atom.right == Var(x):
                bound = atom.left
            if bound is not None and not (free_vars(bound) & evolved):
                return x, atom, parts[:i] + parts[i + 1:]
    return None


__all__ = ["Split", "split_problem", "LoopSite", "ODESite", "sites", "is_discrete", "flatten", "conjuncts", "clock"]
