"""``--changed`` and symbolic links: a link's target is what a verification reads, and git
records the link itself (its target's name), so a link that is re-pointed, or whose target
changes, must verify the model that reads through it (``--changed`` never less strict than
``--all``)."""
import os
import shutil

import pytest

from test_gate_changed import FALSE, HINT, TRUE, Project, script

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


def test_a_read_file_that_is_a_link_re_pointed_elsewhere_is_verified(project):
    project.write("models/hint.kyx", HINT)
    project.write("data/good.json", '{"ok": true}\n')
    project.write("data/bad.json", '{"ok": false}\n')
    os.symlink("../data/good.json", project.root / "proofs" / "helper.json")
    project.write("proofs/hint.py", script("data", "helper"))
    rev = project.commit()
    assert project.dl("--all")[0] == 0          # proved: records what the script read
    link = project.root / "proofs" / "helper.json"
    link.unlink()
    os.symlink("../data/bad.json", link)        # data/good.json itself is unchanged
    assert project.dl("--all", "--no-cache")[0] == 1
    assert project.changed(rev) == ["hint"]
    assert project.dl("--changed", rev)[0] == 1


def test_a_folder_link_on_the_way_to_a_read_file_re_pointed_is_verified(project):
    project.write("models/hint.kyx", HINT)
    project.write("v1/helper.py", "OK = True\n")
    project.write("v2/helper.py", "OK = False\n")
    os.symlink("../v1", project.root / "proofs" / "lib")
    project.write("proofs/hint.py",
                  "from pathlib import Path\nfrom dl.verify import load_proof_module\n"
                  "H = load_proof_module(Path(__file__).parent / 'lib' / 'helper.py')\n"
                  + script("data", "helper").split("\n", 3)[3])
    rev = project.commit()
    assert project.dl("--all")[0] == 0
    (project.root / "proofs" / "lib").unlink()
    os.symlink("../v2", project.root / "proofs" / "lib")
    assert project.changed(rev) == ["hint"]


def test_a_record_made_before_a_link_was_re_pointed_is_not_believed(project):
    project.write("models/hint.kyx", HINT)
    project.write("v1/helper.py", "OK = True\n")
    project.write("v2/helper.py", "OK = True\n")
    os.symlink("../v1", project.root / "proofs" / "lib")
    project.write("proofs/hint.py",
                  "from pathlib import Path\nfrom dl.verify import load_proof_module\n"
                  "H = load_proof_module(Path(__file__).parent / 'lib' / 'helper.py')\n"
                  + script("data", "helper").split("\n", 3)[3])
    project.commit()
    assert project.dl("--all")[0] == 0          # recorded with lib -> v1
    (project.root / "proofs" / "lib").unlink()
    os.symlink("../v2", project.root / "proofs" / "lib")
    rev = project.commit()                      # green there too, never run
    project.write("v2/helper.py", "OK = False\n")
    assert project.changed(rev) == ["hint"]
    assert project.dl("--changed", rev)[0] == 1


def test_a_dot_dot_after_a_link_is_followed_where_the_system_goes(project):
    # proofs/lnk/../helper.json is v1/helper.json (the parent of the link's target), not
    # proofs/helper.json, which is what the path says when read as text
    project.write("models/hint.kyx", HINT)
    project.write("v1/sub/keep.txt", "")
    project.write("v1/helper.json", '{"ok": true}\n')
    os.symlink("../v1/sub", project.root / "proofs" / "lnk")
    project.write("proofs/hint.py",
                  "import json, types\nfrom pathlib import Path\n"
                  "H = types.SimpleNamespace(OK=json.loads((Path(__file__).parent / 'lnk' / '..'"
                  " / 'helper.json').read_text())['ok'])\n"
                  + script("data", "helper").split("\n", 3)[3])
    rev = project.commit()
    assert project.dl("--all")[0] == 0
    project.write("v1/helper.json", '{"ok": false}\n')
    assert project.changed(rev) == ["hint"]
    assert project.dl("--changed", rev)[0] == 1


def test_a_project_file_reached_through_a_link_in_an_ignored_folder_is_recorded(tmp_path):
    # an editable install by symbolic link (flit install --symlink): site-packages/helpers
    # is the project's proofs/helpers; reading it is reading the project
    from dl.pipeline.reads import ReadRecorder
    root, env = tmp_path / "project", tmp_path / "venv" / "site-packages"
    (root / "proofs" / "helpers").mkdir(parents=True)
    (root / "proofs" / "helpers" / "lemma.py").write_text("OK = True\n")
    env.mkdir(parents=True)
    os.symlink(root / "proofs" / "helpers", env / "helpers")
    rec = ReadRecorder([str(env)], str(root))
    rec.opened(str(env / "helpers" / "lemma.py"), "r", 0)
    rec.opened(str(env / "other.py"), "r", 0)               # the environment's own: not kept
    assert rec.files == {str(root / "proofs" / "helpers" / "lemma.py")}
