"""``--changed`` and symbolic links: a link's target is what a verification reads, and git
records the link itself (its target's name), so a link that is re-pointed, or whose target
changes, must verify the model that reads through it (``--changed`` never less strict than
``--all``)."""
import os
import shutil

import pytest

from test_gate_changed import FALSE, TRUE, Project

pytestmark = pytest.mark.skipif(shutil.which("git") is None or not hasattr(os, "symlink"),
                                reason="needs git and symbolic links")


@pytest.fixture
def project(tmp_path):
    return Project(tmp_path)


def _outside(project, rel: str, text: str) -> None:
    """A file of the repository outside the project (not a .kyx of the project itself)."""
    path = project.top / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")


def test_a_model_that_is_a_link_whose_target_changed_is_verified(project):
    _outside(project, "shared/t.kyx", TRUE)
    os.symlink("../../shared/t.kyx", project.root / "models" / "t.kyx")
    rev = project.commit()
    assert project.dl("--all")[0] == 0
    _outside(project, "shared/t.kyx", FALSE)    # the link is as it was; what it names is not
    assert project.dl("--all")[0] == 1
    assert project.changed(rev) == ["t"]
    assert project.dl("--changed", rev)[0] == 1


def test_a_model_link_that_is_re_pointed_is_verified(project):
    project.write("shared/t.kyx", TRUE)
    project.write("shared/f.kyx", FALSE)
    os.symlink("../shared/t.kyx", project.root / "models" / "t.kyx")
    rev = project.commit()
    assert project.dl("--all")[0] == 0
    (project.root / "models" / "t.kyx").unlink()
    os.symlink("../shared/f.kyx", project.root / "models" / "t.kyx")
    assert project.changed(rev) == ["t"]
