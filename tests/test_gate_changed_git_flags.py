"""``--changed`` and the files git does not look at: ``git update-index --assume-unchanged``
(or ``--skip-worktree``) makes ``git diff`` report a file as unchanged whatever its working
copy holds, so such a file is one git cannot compare — its model is verified."""
import shutil

import pytest

from test_gate_changed import FALSE, TRUE, Project

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")


@pytest.fixture
def project(tmp_path):
    return Project(tmp_path)


@pytest.mark.parametrize("flag", ["--assume-unchanged", "--skip-worktree"])
def test_a_model_git_is_told_not_to_look_at_is_verified(project, flag):
    project.write("models/t.kyx", TRUE)
    rev = project.commit()
    assert project.dl("--all")[0] == 0
    project.git("update-index", flag, "project/models/t.kyx")
    project.write("models/t.kyx", FALSE)        # git diff says nothing about it
    assert project.dl("--all")[0] == 1
    assert project.changed(rev) == ["t"]
    assert project.dl("--changed", rev)[0] == 1


def test_other_models_are_still_skipped(project):
    project.write("models/t.kyx", TRUE)
    project.write("models/u.kyx", TRUE.replace('"t"', '"u"'))
    rev = project.commit()
    project.git("update-index", "--assume-unchanged", "project/models/t.kyx")
    assert project.changed(rev) == ["t"]
