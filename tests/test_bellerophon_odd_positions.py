"""Red team: Bellerophon tactic texts at sub-positions, odd locators and positions that do not
exist.  Each is run without the ``auto`` fallback on a false entry (``x = 0`` reaches ``x = 2``
at t = 2 along ``x' = 1``): none may prove it, and none may end in a traceback.

Found here: ``dI(1.0)`` (the sub-position of ``x = 0``, a comparison, not an ODE) and ``dI(1)``
or ``loop(..., 1)`` on a formula that is not a box raised AttributeError out of ``dl verify``.
"""
import pytest

from dl.verify import verify_file

FALSE = "x = 0 -> [{x' = 1}] x <= 1"
TACTICS = [
    "dI(1.0)", "dI(1)", 'loop("x = 0", 1)', "implyR(1); dI(-1.0)", "implyR(1); dI(1.7.7)",
    "implyR(1); dI(99)", "solve(1.1)", "implyR(1); solve(1.1)", "dI(1.1)", "dIClose(1.1)",
    "QE(1.1)", "master(1.1)", "ODE(1.1)",
    """solve('R=="x = 0 -> #[{x' = 1}] x <= 1#")""",
    """dIClose('R=="x = 0 -> #[{x' = 1}] x <= 1#")""",
    """dI('R=="#x = 0# -> [{x' = 1}] x <= 1")""",
    'implyR(1); dC("x <= old(x)", 1); <(dW(1); QE, dI(1))',
    'implyR(1); dC("x <= 1", 1); <(nil, dW(1); QE)',
    'implyR(1); cut("false"); <(closeFalse(-2), nil)',
    "implyR(1); (dW(1))*", 'expand "Q"; QE', "closeTrue(1.1)",
]


@pytest.mark.parametrize("tactic", TACTICS)
def test_no_tactic_text_proves_a_false_entry_or_raises(tmp_path, tactic):
    path = tmp_path / "t.kyx"
    path.write_text(f'ArchiveEntry "t"\nProgramVariables Real x; End.\nProblem\n  {FALSE}\nEnd.\n'
                    f'Tactic "t"\n  {tactic}\nEnd.\nEnd.\n')
    res = verify_file(path, timeout=3, fallback=False)        # no traceback out of here
    assert not res.error, res.error
    (e,) = res.entries
    assert e.status in ("open", "error"), f"{tactic}: {e.status} {e.message}"
    assert e.message


def test_dI_at_a_sub_position_that_is_no_ode_says_so(tmp_path):
    path = tmp_path / "t.kyx"
    path.write_text(f'ArchiveEntry "t"\nProgramVariables Real x; End.\nProblem\n  {FALSE}\nEnd.\n'
                    f'Tactic "t"\n  dI(1.0)\nEnd.\nEnd.\n')
    (e,) = verify_file(path, timeout=3, fallback=False).entries
    assert e.status == "error" and "not a box" in e.message, e.message
