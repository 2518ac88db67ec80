"""docs/ci.md's workflow examples work as documented: the plain steps install dl (not the
user's repository), the shard example has a merge job, and its jobs' `dl` commands, run in
order on a small project (two shards, the artifacts laid out as download-artifact lays them
out, one shared DL_REPORT_KEY), give a merged report — red when a model is false."""
import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

import dl.cli as cli

yaml = pytest.importorskip("yaml")

ROOT = Path(__file__).resolve().parent.parent
DOC = (ROOT / "docs" / "ci.md").read_text(encoding="utf-8")
TRUE = 'ArchiveEntry "t{i}"\nProgramVariables Real x; End.\nProblem x > {i} -> x > 0 End.\nEnd.\n'
FALSE = 'ArchiveEntry "f"\nProgramVariables Real x; End.\nProblem x > 0 -> x > 1 End.\nEnd.\n'


def _yaml_blocks() -> list:
    return [yaml.safe_load(b) for b in re.findall(r"```yaml\n(.*?)```", DOC, re.S)]


def _workflow() -> dict:
    (wf,) = [b for b in _yaml_blocks() if isinstance(b, dict) and "jobs" in b
             and "strategy" in b["jobs"].get("verify", {})]
    return wf


def _runs(job: dict) -> list[str]:
    return [s["run"] for s in job["steps"] if "run" in s]


def test_every_install_in_the_docs_installs_dl_not_the_users_repository():
    installs = re.findall(r"pip install ([^\n`]*)", DOC)
    assert installs
    for args in installs:
        assert "dl-verify" in args, args                  # never `pip install -e .`
        assert not re.search(r"(^|\s)(-e\s+)?\.(\s|$)", args), args


def test_the_shard_example_has_a_merge_job_that_runs_after_every_shard():
    jobs = _workflow()["jobs"]
    merge = [j for j in jobs.values() if "dl report merge" in " ".join(_runs(j))]
    assert len(merge) == 1
    (job,) = merge
    assert job["needs"] == "verify" and "always()" in job["if"]
    assert any(s.get("uses", "").startswith("actions/download-artifact@") for s in job["steps"])
    assert "DL_REPORT_KEY" in _workflow().get("env", {})
    checkout = [s for s in jobs["verify"]["steps"] if s.get("uses", "").startswith("actions/checkout@")]
    assert checkout[0]["with"]["fetch-depth"] == 0


def _dl_commands(run: str) -> list[list[str]]:
    return [shlex.split(line.split("bin/dl ", 1)[1]) for line in run.splitlines()
            if "bin/dl " in line]


def test_the_documented_commands_parse():
    parser = cli.build_parser()
    for job in _workflow()["jobs"].values():
        for run in _runs(job):
            for argv in _dl_commands(run.replace("${{ matrix.shard }}", "1/2")):
                parser.parse_args(argv)                  # exits (fails the test) if not


@pytest.mark.parametrize("red", [False, True], ids=["green", "red"])
def test_the_shard_example_runs_and_merges(tmp_path, monkeypatch, red):
    wf = _workflow()
    jobs = wf["jobs"]
    workspace = tmp_path / "ws"
    (workspace / "models").mkdir(parents=True)
    for i in range(3):
        (workspace / "models" / f"m{i}.kyx").write_text(TRUE.format(i=i + 1))
    if red:
        (workspace / "models" / "z.kyx").write_text(FALSE)
    shim = workspace / ".venv" / "bin" / "dl"
    shim.parent.mkdir(parents=True)
    shim.write_text(f'#!/bin/sh\nexec "{sys.executable}" "{ROOT / "cli.py"}" "$@"\n')
    shim.chmod(0o755)
    env = {**os.environ, "DL_REPORT_KEY": "the repository secret",
           "PYTHONPATH": str(ROOT)}

    def run(script: str, cwd: Path, home: str) -> int:
        lines = [ln for ln in script.splitlines() if "bin/dl " in ln]   # the dl steps only
        out = subprocess.run(["bash", "--noprofile", "--norc", "-eo", "pipefail", "-c",
                              "\n".join(lines)], cwd=cwd,
                             env={**env, "XDG_CACHE_HOME": str(tmp_path / home)},
                             capture_output=True, text=True, timeout=600)
        return out.returncode

    shards = jobs["verify"]["strategy"]["matrix"]["shard"]
    for index, shard in enumerate(shards):           # each on its own runner (its own key)
        for script in _runs(jobs["verify"]):
            if "bin/dl " in script:
                code = run(script.replace("${{ matrix.shard }}", shard), workspace,
                           f"runner{index}")
        artifact = workspace / "shards" / f"dl-{index}"     # download-artifact's layout
        artifact.mkdir(parents=True)
        for f in ("dl.json", "dl.xml"):
            (workspace / f).replace(artifact / f)
    merge_job = [j for j in jobs.values() if "dl report merge" in " ".join(_runs(j))][0]
    (script,) = [r for r in _runs(merge_job) if "dl report merge" in r]
    code = run(script, workspace, "merger")
    assert code == (1 if red else 0)
    doc = json.loads((workspace / "dl.json").read_text())
    assert doc["merge"]["key"] == "DL_REPORT_KEY" and doc["merge"]["files_not_at_hand"] == []
    assert len([e for f in doc["files"] for e in f["entries"]]) == (4 if red else 3)
