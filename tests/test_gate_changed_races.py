"""``--changed`` and files that change while a proof script runs (an editor saving the script,
a helper regenerated): a record says "with these contents, the item read exactly these
files", so it may only be kept when every recorded file is, at the end of the run, the file
the run read — else it would describe a script that never ran."""
import shutil
from pathlib import Path

import pytest

from test_gate_changed import HINT, Project, script

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")


@pytest.fixture
def project(tmp_path):
    return Project(tmp_path)


# the later version of the script: it reads helper.json
LATER = script("data", "helper")
# the version that runs: it proves the entry without any helper, then "the editor saves" the
# later version over it (as if the developer saved while the run was going on)
EARLIER = ("from pathlib import Path\nfrom dl.tactics.auto import auto\n"
           "import types\nH = types.SimpleNamespace(OK=True)\n"
           + script("data", "helper").split("\n", 3)[3]
           + "\n_real_prove = prove\n\ndef prove(s):\n    _real_prove(s)\n"
           "    Path(__file__).write_text(LATER_TEXT)\n")


def test_a_script_saved_during_its_run_leaves_no_record_of_the_version_that_did_not_run(project):
    project.write("models/hint.kyx", HINT)
    project.write("proofs/helper.json", '{"ok": true}\n')
    project.write("proofs/hint.py", f"LATER_TEXT = {LATER!r}\n" + EARLIER)
    assert project.dl("--all")[0] == 0          # the earlier version ran and proved
    assert (project.root / "proofs" / "hint.py").read_text() == LATER
    rev = project.commit()                       # green there: the later version reads ok=true
    project.write("proofs/helper.json", '{"ok": false}\n')
    assert project.dl("--all", "--no-cache")[0] == 1
    assert project.changed(rev) == ["hint"]
    assert project.dl("--changed", rev)[0] == 1
