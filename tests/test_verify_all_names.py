"""``dl verify --all`` verifies every ``models/*.kyx`` of the project, whatever the model is
called: a model whose name is also a path in the working directory (``proofs.kyx`` beside
the ``proofs/`` folder, ``models.kyx``) is still that model, not the folder."""
import contextlib
import io
import os

import pytest

import dl.cli as cli

TRUE = 'ArchiveEntry "t"\nProgramVariables Real x; End.\nProblem x > 1 -> x > 0 End.\nEnd.\n'


@pytest.mark.parametrize("name", ["proofs", "models", "x.kyx"])
def test_a_model_named_like_a_path_here_is_verified_by_all(tmp_path, name):
    (tmp_path / "models").mkdir()
    (tmp_path / "proofs").mkdir()
    (tmp_path / "models" / f"{name}.kyx").write_text(TRUE)
    (tmp_path / "x.kyx").write_text("not the model: a file of the working directory\n")
    out = io.StringIO()
    here = os.getcwd()
    os.chdir(tmp_path)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            code = cli.main(["verify", "--all", "-q", "--no-cache"])
    finally:
        os.chdir(here)
    assert code == 0, out.getvalue()


FALSE = 'ArchiveEntry "f"\nProgramVariables Real x; End.\nProblem x > 0 -> x > 1 End.\nEnd.\n'


def test_a_false_model_is_not_passed_by_a_true_file_of_the_same_name_here(tmp_path):
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "x.kyx.kyx").write_text(FALSE)
    (tmp_path / "x.kyx").write_text(TRUE)       # not a model of the project
    out = io.StringIO()
    here = os.getcwd()
    os.chdir(tmp_path)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            code = cli.main(["verify", "--all", "-q", "--no-cache"])
    finally:
        os.chdir(here)
    assert code == 1, out.getvalue()
