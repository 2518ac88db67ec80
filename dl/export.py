"""``dl export``: a self-contained .kyx archive of a model, with a Bellerophon tactic.

The tactic is generated from the kernel proof that ``dl verify`` builds: the recorded rule
applications are rebuilt into a proof tree and each rule is written under its KeYmaera X
name.  A rule of our kernel with no KeYmaera X tactic of exactly its meaning (``CE``,
``CMon``, most ``dropODE`` steps, …) is never written under a name KeYmaera X could read as
something else: its branch is a comment naming the step, followed by ``auto``, and
:func:`export_model` lists every such step (on stderr from ``dl export``).  ``weaken`` is
written as the ``hideL``/``hideR`` steps it stands for.  KeYmaera X is not available on this
machine, so the generated tactic has not been run there; it is a faithful transcript of our
proof, not a certified KeYmaera X proof.  Positions are our kernel's (KeYmaera X orders a
sequent differently after some propositional steps; our own interpreter reads them so).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from dl.parse import TacticText, parse_archive, write_entry
from dl.kernel import Provable
from dl.printer import pretty
from dl.verify import load_proof_module, proof_for, resolve_target
from dl.tactics.auto import auto
from dl.tactics.core import ProofSession

# number of premises each kernel rule produces (fixed for every rule of dl.kernel)
PREMISES = {
    "close": 0, "close_true": 0, "close_false": 0, "qe": 0,
    "andR": 2, "orL": 2, "implyL": 2, "equivL": 2, "equivR": 2, "cut": 2, "dC": 2, "dI": 2,
    "dbx": 2, "barrier": 2, "monotone": 2, "loop": 3, "CE": 2, "CMon": 2, "diamond_refine": 2,
    "game_loop": 3, "game_converge": 3, "game_monotone": 2,
    "dRI": 2, "dbx_rational": 3, "real_induction": 3,
}

# kernel rules written under their own name: KeYmaera X has a tactic of that name with the
# same premises (the others are in _tactic's table, or are not KeYmaera X tactics at all)
SAME_NAME = frozenset({
    "notL", "notR", "andL", "andR", "orL", "orR", "implyL", "implyR", "equivL", "equivR",
    "allR", "existsL", "composeb", "choiceb", "testb", "randomb", "assignb", "dW",
    "assignd", "randomd", "testd", "composed", "choiced",
})

# why a kernel rule is not written as a KeYmaera X tactic (the branch becomes `auto`)
NOT_KEYMAERA_X = {
    "CE": "KeYmaera X's CE/CMon work on an equivalence or implication C{A} <-> C{B} with the "
          "context hidden, and CEat takes a proved fact, not a formula",
    "CMon": "KeYmaera X's CMon works on an implication C{A} -> C{B} with the context hidden",
    "dropODE": "KeYmaera X's dGi drops only the left-most equations of an ODE",
    "diamond_solve": "KeYmaera X's solve on a diamond leaves a premise of another shape",
    "solveL": "KeYmaera X's solve in the antecedent leaves a formula of another shape",
    "diamond_refine": "no KeYmaera X tactic with these premises is known to this exporter",
    "diamond_ghost": "no KeYmaera X tactic drops affine equations under a diamond",
    "game_loop": "KeYmaera X's loop on a game keeps the context its own way; ours carries the "
                 "constant facts in the invariant",
    "game_monotone": "KeYmaera X's monotonicity tactics keep a context",
    "game_converge": "KeYmaera X's con names the variant; its premises are ordered differently",
    "dRI": "KeYmaera X's dRI computes its own rank and closes the identity itself",
    "dbx_rational": "KeYmaera X's dbx takes one cofactor term, not a numerator and a denominator",
    "real_induction": "KeYmaera X's ODEinv/sAI computes its own progress formulas and ranks",
}

# KeYmaera X branch labels, in our kernel's premise order (the tactic is written in KeYmaera X's
# order: loop Init, Post, Step; cut and dC Use, Show)
BRANCH_LABELS = {"loop": ("Init", "Step", "Post"), "cut": ("Show", "Use"), "dC": ("Show", "Use")}


@dataclass
class Node:
    rule: str = ""
    args: tuple = ()
    children: list["Node"] = field(default_factory=list)
    goal: object = None          # the sequent the rule was applied to, when known (a Sequent)


def proof_tree(p: Provable, log=None) -> Node:
    """The tree of ``p``'s steps.  With ``log`` (a session's ``rule_log``, one entry per step)
    each node knows its goal sequent and how many premises the kernel left; without it the
    counts come from :data:`PREMISES`."""
    if log is not None and len(log) != len(p.steps):
        raise ValueError("the rule log does not match the proof's steps")
    root = Node()
    open_nodes = [root]
    for i, step in enumerate(p.steps):
        node = open_nodes[step.goal]
        node.rule, node.args = step.rule, step.args
        if log is not None:
            node.goal, k = log[i].goal, len(log[i].premises)
        else:
            k = PREMISES.get(step.rule, 1)
        node.children = [Node() for _ in range(k)]
        open_nodes[step.goal:step.goal + 1] = node.children
    return root


def _q(x) -> str:
    return '"' + pretty(x).replace('"', '\\"') + '"'


def _factor(t) -> str:
    """A term as a factor/summand of ``a*y+b``: parenthesised unless atomic."""
    from dl.syntax import Number, Var
    text = pretty(t)
    if isinstance(t, Var) or (isinstance(t, Number) and t.value >= 0):
        return text
    return f"({text})"


# rules whose two premises KeYmaera X's tactic closes itself by QE (dI, dbx, barrier)
_CLOSING_ODE_RULES = ("dI", "dbx", "barrier")


def _not_keymaera_x(node: Node, notes: list[str] | None, why: str) -> str:
    """The branch of a step that is not a KeYmaera X tactic: a comment, then ``auto``."""
    step = f"{node.rule}({', '.join(map(str, node.args))})"
    if notes is not None:
        notes.append(f"{step}: {why}")
    return f"/* not a KeYmaera X tactic: our {step} ({why}) */ auto"


def _hides(node: Node) -> str | None:
    """``weaken`` as the ``hideR``/``hideL`` steps it stands for: succedent first, then the
    antecedent, each from the last position down, so no step moves a position still to come
    (the order ``_hide_all_but`` used when it hid one formula per step).  None if the goal is
    not known."""
    if node.goal is None:
        return None
    keep_ante, keep_succ = (set(k) for k in node.args)
    succ = [f"hideR({i})" for i in range(len(node.goal.succ), 0, -1) if i not in keep_succ]
    ante = [f"hideL({-i})" for i in range(len(node.goal.ante), 0, -1) if -i not in keep_ante]
    return " ; ".join(succ + ante) or "nil"


def _dgi(node: Node) -> str | None:
    """``dropODE`` as KeYmaera X's ``dGi``, which drops the left-most equation of the ODE at
    the position (DGi: [{x'=f(x)&Q}]P -> \\forall y [{y'=g(x,y),x'=f(x)&Q}]P): exact when the
    dropped variables are the ODE's first equations; None otherwise."""
    from dl.syntax import Box
    if node.goal is None:
        return None
    pos, drop = node.args
    f = node.goal.at(pos)
    if pos < 0 or not isinstance(f, Box):
        return None
    first = tuple(f.program.variables[:len(drop)])
    if set(first) != set(drop):
        return None
    return " ; ".join([f"dGi({pos})"] * len(drop))


def _tactic(node: Node, notes: list[str] | None = None) -> str:
    """The tactic text of ``node``'s subtree; steps that are not KeYmaera X tactics are
    appended to ``notes``."""
    if not node.rule:
        return "auto /* left open by our proof */"
    r, a = node.rule, node.args
    # dI (dbx, barrier) whose premises both close by arithmetic is KeYmaera X's dI: it runs
    # QE itself and leaves no goal.  Otherwise there is no KeYmaera X tactic with the same
    # premises; the branch is handed to auto.
    if r in _CLOSING_ODE_RULES:
        if all(c.rule == "qe" for c in node.children):
            return f"dbx({_q(a[1])}, {a[0]})" if r == "dbx" else f"{r}({a[0]})"
        return _not_keymaera_x(node, notes, f"KeYmaera X's {r} closes its premises by QE, "
                                            f"ours are not closed by QE alone")
    head = {
        "close": lambda: "id", "close_true": lambda: f"closeTrue({a[0]})",
        "close_false": lambda: f"closeFalse({a[0]})",
        "qe": lambda: "QE",
        "hide": lambda: f"hideL({a[0]})" if a[0] < 0 else f"hideR({a[0]})",
        "weaken": lambda: _hides(node),
        "dropODE": lambda: _dgi(node),
        "cut": lambda: f"cut({_q(a[0])})",
        # KeYmaera X: discreteGhost(term, ghost name, position)
        "ghost": lambda: f"discreteGhost({_q(a[1])}, {_q(_var(a[0]))}, 1)",
        "abbreviate": lambda: f"abbrv({_q(a[1])}, {_q(_var(a[0]))})",
        "loop": lambda: f"loop({_q(a[1])}, {a[0]})",
        "dC": lambda: f"dC({_q(a[1])}, {a[0]})",
        "dG": lambda: f"dG(\"{{{a[1]}'={_factor(a[2])}*{a[1]}+{_factor(a[3])}}}\", {a[0]})",
        "existsR_assign": lambda: f"existsR({_q(a[1])}, {a[0]})",
        "allL": lambda: f"allL({_q(a[1])}, {a[0]})",
        "existsR": lambda: f"existsR({_q(a[1])}, {a[0]})",
        "assignb_eq": lambda: f"assignEquality({a[0]})",
        "assignb_forall": lambda: f"assignbeq({a[0]})",     # KeYmaera X's [:=] assign equality
        "box_and": lambda: f"boxAnd({a[0]})", "diamond_or": lambda: f"diamondOr({a[0]})",
        "dualb": lambda: f"dualDirectb({a[0]})", "duald": lambda: f"dualDirectd({a[0]})",
        "loop_unfold": lambda: f"iterated({a[0]})", "box_dual": lambda: f"boxd({a[0]})",
        "vacuous": lambda: f"V({a[0]})",
    }.get(r)
    text = head() if head is not None else None
    if text is None and r in SAME_NAME:
        text = f"{r}({', '.join(map(str, a))})" if a else r
    if text is None:
        if r in ("box_forall", "box_implies_constant", "monotone", "godel", "diamond"):
            why = "no direct KeYmaera X counterpart"
        elif r in ("weaken", "dropODE") and node.goal is None:
            why = "the goal it was applied to is not known here"
        else:
            why = NOT_KEYMAERA_X.get(r, "no KeYmaera X tactic with these premises")
        return _not_keymaera_x(node, notes, why)
    kids = node.children
    if r == "existsR_assign" and len(kids) == 1 and kids[0].rule in ("assignb", "assignb_eq") \
            and kids[0].args[:1] == a[:1]:
        # KeYmaera X's existsR executes the witnessing assignment itself (by substitution, or
        # as an equation in the antecedent): the step after ours is part of it
        kids = kids[0].children
    if not kids:
        return text
    if len(kids) == 1:
        return f"{text} ; {_tactic(kids[0], notes)}"
    if r in ("cut", "dC"):           # KeYmaera X lists the "Use" branch first
        inner = f'"Use": {_tactic(kids[1], notes)}, "Show": {_tactic(kids[0], notes)}'
    elif r == "loop":                # our premises are Init, Step, Post; KeYmaera X's Init, Post, Step
        init, step, post = kids
        inner = (f'"Init": {_tactic(init, notes)}, "Post": {_tactic(post, notes)}, '
                 f'"Step": {_tactic(step, notes)}')
    else:
        inner = ", ".join(_tactic(k, notes) for k in kids)
    return f"{text} ; <({inner})"


def _var(name: str):
    from dl.syntax import Var
    return Var(name)


def _stderr(line: str) -> None:
    print(f"dl export: {line}", file=sys.stderr)


def export_model(target: str, warn: Callable[[str], None] | None = _stderr) -> str:
    """The exported archive's text.  Every step that is not written as a KeYmaera X tactic is
    named in a comment of the tactic and reported through ``warn`` (stderr by default)."""
    model, proof = resolve_target(target)
    if not model.exists():
        raise FileNotFoundError(f"no such model or file: {target} (looked for {model})")
    archive = parse_archive(model.read_text(encoding="utf-8-sig"), str(model))
    module = load_proof_module(proof) if proof else None
    out, missing = [], 0
    for entry in archive.entries:
        script = proof_for(module, entry)
        session = ProofSession(entry.expanded_problem())
        if script:
            script(session)
        else:
            auto(session)
        status = "proved" if session.proved else "NOT proved"
        notes: list[str] = []
        text = _tactic(proof_tree(session.provable, session.rule_log), notes)
        tactic = TacticText(f"dl export ({status} by {'proofs/' + Path(proof).name if script else 'auto'})",
                            text)
        missing += len(notes)
        if warn is not None:
            for n in notes:
                warn(f"{entry.name}: not a KeYmaera X tactic, written as auto: {n}")
        exported = type(entry)(entry.kind, entry.name, entry.meta, entry.definitions,
                               entry.program_variables, entry.problem,
                               tuple(entry.tactics) + (tactic,), shared=entry.shared)
        out.append(write_entry(exported))
    header = (f"/* Exported by `dl export {target}` from {model.name}.\n"
              f" * The Tactic blocks transcribe our kernel proof using KeYmaera X tactic names;\n"
              f" * they have not been run in KeYmaera X."
              + (f"\n * {missing} step(s) have no KeYmaera X tactic of the same meaning; each is a"
                 f"\n * comment 'not a KeYmaera X tactic' followed by auto." if missing else "")
              + " */\n")
    return header + "\n".join(out)
