"""Folder and glob targets, as CI configurations write them: `dl verify models/` and
`dl verify 'models/*.kyx'` (quoted: dl expands the pattern, as from a GitHub Action's input)."""
import json

import pytest

import dl.cli as cli
from dl.pipeline.locate import expand_targets

TRUE = 'ArchiveEntry "t"\nProgramVariables Real x; End.\nProblem x > 1 -> x > 0 End.\nEnd.\n'
FALSE = 'ArchiveEntry "f"\nProgramVariables Real x; End.\nProblem x > 0 -> x > 1 End.\nEnd.\n'


@pytest.fixture
def project(tmp_path, monkeypatch):
    (tmp_path / "models" / "open").mkdir(parents=True)
    (tmp_path / "proofs").mkdir()
    (tmp_path / "models" / "b.kyx").write_text(TRUE)
    (tmp_path / "models" / "a.kyx").write_text(TRUE)
    (tmp_path / "models" / "open" / "bad.kyx").write_text(FALSE)
    (tmp_path / "models" / "notes.txt").write_text("not a model")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _files(report: dict) -> list[str]:
    return [f["file"] for f in report["files"]]


@pytest.mark.parametrize("target", ["models", "models/", "models/*.kyx", "models/[ab].kyx"])
def test_a_folder_or_a_pattern_verifies_its_archives(project, target):
    out = project / "r.json"
    assert cli.main(["verify", target, "--json", str(out), "-q", "--no-cache"]) == 0
    assert _files(json.loads(out.read_text())) == ["models/a.kyx", "models/b.kyx"]


def test_models_open_is_named_explicitly_or_not_at_all(project):
    assert expand_targets(["models/"]) == ["models/a.kyx", "models/b.kyx"]
    assert expand_targets(["models/open/"]) == ["models/open/bad.kyx"]
    assert expand_targets(["models/**/*.kyx"]) == ["models/a.kyx", "models/b.kyx",
                                                   "models/open/bad.kyx"]
    assert cli.main(["verify", "models/open", "-q", "--no-cache"]) == 1


def test_a_proof_script_is_found_for_a_folders_models(project):
    (project / "proofs" / "a.py").write_text("def prove(s):\n    pass\n")   # proves nothing
    assert cli.main(["verify", "models/", "-q", "--no-cache"]) == 1


@pytest.mark.parametrize("target", ["models/*.kya", "nowhere/", "proofs"])
def test_a_pattern_or_folder_with_nothing_to_verify_is_an_error(project, target, capsys):
    assert cli.main(["verify", target, "-q", "--no-cache"]) == 2
    err = capsys.readouterr().err
    assert target.rstrip("/") in err


def test_names_and_files_are_unchanged(project):
    assert expand_targets(["a", "models/b.kyx"]) == ["a", "models/b.kyx"]
    assert expand_targets(["models/", "models/a.kyx"]) == ["models/a.kyx", "models/b.kyx"]
