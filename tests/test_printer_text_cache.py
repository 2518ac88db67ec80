"""The printer keeps each node's text on the node: the text must be what printing from
scratch gives, and equal trees with different ``@invariant`` hints keep their own texts."""
from __future__ import annotations

import copy
import pickle

from dl.parse import parse_formula
from dl.printer import pretty


def test_memoised_text_is_the_text_printed_from_scratch():
    f = parse_formula("x > 0 & [{x := x + 1; ++ ?x < 5;}*] (x > 0 -> \\forall y (y^2 >= -(x)))")
    first = pretty(f)
    fresh = pickle.loads(pickle.dumps(f))    # the same tree, no cached text (not pickled)
    assert not hasattr(fresh, "_pp")
    assert pretty(fresh) == first == pretty(f) == str(f)
    assert parse_formula(first) == f
    # a subformula printed inside its parent and on its own agrees too
    inner = f.right
    assert pretty(inner) == pretty(copy.deepcopy(inner))


def test_annotations_are_printed_per_node_not_per_equal_tree():
    a = parse_formula("[{x := x + 1;}* @invariant(x > 0)] x > 0")
    b = parse_formula("[{x := x + 1;}*] x > 0")
    assert a == b                                   # annotations take no part in equality
    assert "@invariant(x > 0)" in pretty(a)
    assert "@invariant" not in pretty(b)
    assert "@invariant(x > 0)" in pretty(a)         # and the first print did not leak
