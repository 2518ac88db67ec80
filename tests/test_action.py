"""action.yml: a valid composite action whose steps call the real `dl verify` with real flags.

Besides reading the YAML, the verify step's own script is run with bash, with the action's
environment (``RUNNER_TEMP`` pointing at a directory whose ``dl-venv/bin/dl`` is this
checkout's CLI), on a true and a false model: the step must succeed, resp. fail, and write
the JUnit report where the ``junit`` input says.  Then the whole action runs as GitHub runs a
composite action (``run_composite``): expressions evaluated, ``if:`` conditions, each ``run:``
step with ``bash --noprofile --norc -eo pipefail``, the install step for real (pip, offline,
from a copy of this checkout), ``actions/setup-python`` and ``actions/cache`` emulated — the
cache's path must be where dl keeps its cache, so a second job starts warm.
"""
import json
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

yaml = pytest.importorskip("yaml")

ROOT = Path(__file__).resolve().parent.parent
ACTION = ROOT / "action.yml"
INPUTS = {"python-version", "targets", "junit", "args", "cache"}


@pytest.fixture(scope="module")
def action() -> dict:
    return yaml.safe_load(ACTION.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def verify_help() -> str:
    out = subprocess.run([sys.executable, str(ROOT / "cli.py"), "verify", "--help"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0
    return out.stdout


def _run_steps(action) -> list[dict]:
    return [s for s in action["runs"]["steps"] if "run" in s]


def _verify_step(action) -> dict:
    steps = [s for s in _run_steps(action) if re.search(r"/dl\"? verify\b", s["run"])]
    assert len(steps) == 1, "exactly one step runs dl verify"
    return steps[0]


def test_action_is_a_composite_with_the_expected_inputs(action):
    assert action["name"] and action["description"]
    assert action["runs"]["using"] == "composite"
    assert set(action["inputs"]) == INPUTS
    for name, spec in action["inputs"].items():
        assert spec.get("description"), name
        assert spec.get("required") is False and "default" in spec, name
    assert action["inputs"]["targets"]["default"] == "--all"
    for step in _run_steps(action):
        assert step.get("shell") == "bash"       # composite run steps must name their shell


def test_every_input_and_expression_refers_to_something_real(action):
    text = ACTION.read_text(encoding="utf-8")
    used = set(re.findall(r"\$\{\{\s*inputs\.([A-Za-z0-9_-]+)\s*\}\}", text)) | \
        set(re.findall(r"\n\s*if: .*?inputs\.([A-Za-z0-9_-]+)", text))
    assert used == INPUTS                        # each input used, none invented
    for step in _run_steps(action):              # inputs never pasted into a shell script
        assert "${{" not in step["run"], step["name"]


def test_installs_from_the_actions_own_checkout(action):
    install = [s for s in _run_steps(action) if "pip install" in s["run"]]
    assert len(install) == 1 and '"$GITHUB_ACTION_PATH"' in install[0]["run"]
    setup = [s for s in action["runs"]["steps"] if s.get("uses", "").startswith("actions/setup-python@")]
    assert setup and setup[0]["with"]["python-version"] == "${{ inputs.python-version }}"


def test_run_steps_use_real_dl_verify_flags(action, verify_help):
    step = _verify_step(action)
    flags = set(re.findall(r"(?<![\w-])(--[a-z][a-z-]*)", step["run"]))
    assert "--junit" in flags
    # the documented default and the examples in the descriptions are real flags too
    flags |= set(re.findall(r"(?<![\w-])(--[a-z][a-z-]*)",
                            action["inputs"]["targets"]["default"] + " " +
                            action["inputs"]["args"]["description"]))
    for flag in sorted(flags):
        assert re.search(rf"(?<![\w-]){re.escape(flag)}\b", verify_help), flag


TRUE_MODEL = """ArchiveEntry "grows"
ProgramVariables Real x; End.
Problem x >= 0 -> [{x' = 2}] x >= 0 End.
End.
"""
FALSE_MODEL = """ArchiveEntry "falls"
ProgramVariables Real x; End.
Problem x >= 0 -> [{x' = -1}] x >= 0 End.
End.
"""


def _run_verify_step(action, tmp_path, targets: str, args: str = "") -> tuple[int, Path]:
    bin_dir = tmp_path / "runner" / "dl-venv" / "bin"
    bin_dir.mkdir(parents=True)
    dl = bin_dir / "dl"
    dl.write_text(f'#!/bin/sh\nexec "{sys.executable}" "{ROOT / "cli.py"}" "$@"\n')
    dl.chmod(0o755)
    junit = tmp_path / "reports" / "dl.xml"
    junit.parent.mkdir()
    env = {**os.environ, "RUNNER_TEMP": str(tmp_path / "runner"), "DL_TARGETS": targets,
           "DL_JUNIT": str(junit), "DL_ARGS": args}
    out = subprocess.run(["bash", "-e", "-c", _verify_step(action)["run"]], cwd=tmp_path,
                         env=env, capture_output=True, text=True, timeout=600)
    return out.returncode, junit


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_the_verify_step_passes_a_true_model_and_fails_a_false_one(action, tmp_path):
    (tmp_path / "true.kyx").write_text(TRUE_MODEL)
    (tmp_path / "false.kyx").write_text(FALSE_MODEL)
    rc, junit = _run_verify_step(action, tmp_path / "a", str(tmp_path / "true.kyx"), "--no-cache")
    assert rc == 0
    cases = ET.parse(junit).getroot().iter("testcase")
    assert [c.get("name") for c in cases] == ["grows"]
    # two targets on two lines, as a multi-line `targets:` input gives them
    rc, junit = _run_verify_step(action, tmp_path / "b",
                                 f"{tmp_path / 'true.kyx'}\n{tmp_path / 'false.kyx'}", "--no-cache")
    assert rc == 1
    root = ET.parse(junit).getroot()
    failed = [c.get("name") for c in root.iter("testcase") if c.find("failure") is not None]
    assert failed == ["falls"]


# ───────────────────── the whole action, as GitHub runs a composite action ─────────────────────

SKIP = shutil.ignore_patterns(".venv", ".git", "build", "dist", "*.egg-info", "__pycache__",
                              ".pytest_cache", ".hypothesis", ".dl-cache", "dl-traces")


def _expand(text: str, inputs: dict, context: dict) -> str:
    """``${{ ... }}`` as GitHub evaluates it, for the contexts a composite action has; any
    other expression fails the test (the action must not rely on what we do not know)."""
    def one(m):
        expr = m.group(1).strip()
        if expr.startswith("inputs."):
            return inputs[expr[len("inputs."):]]
        assert expr in context, f"unknown expression in action.yml: {expr}"
        return context[expr]
    return re.sub(r"\$\{\{(.*?)\}\}", one, str(text))


def _condition(expr: str, inputs: dict) -> bool:
    m = re.fullmatch(r"\s*inputs\.([\w-]+)\s*==\s*'([^']*)'\s*", expr)
    assert m, f"an if: the test cannot evaluate: {expr}"
    return inputs[m.group(1)] == m.group(2)


def run_composite(action: dict, given: dict, workspace: Path, runner: Path, store: Path,
                  source: Path) -> tuple[int, list[str]]:
    """Run the action's steps in ``workspace``; returns (exit code of the first failing step
    or 0, names of the steps run).  ``store`` plays GitHub's cache storage."""
    inputs = {k: str(v.get("default", "")) for k, v in action["inputs"].items()}
    inputs.update(given)
    home = runner / "home"
    home.mkdir(parents=True, exist_ok=True)
    shim = runner / "tool"                       # setup-python puts its python on PATH
    shim.mkdir(exist_ok=True)
    if not (shim / "python").exists():
        (shim / "python").symlink_to(sys.executable)
    context = {"runner.os": "Linux", "github.sha": "0" * 40, "github.run_id": "1"}
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "XDG_CACHE_HOME")}
    import sysconfig
    env.update({
        "HOME": str(home), "RUNNER_TEMP": str(runner / "temp"), "GITHUB_ACTION_PATH": str(source),
        "GITHUB_WORKSPACE": str(workspace), "PATH": f"{shim}{os.pathsep}{env.get('PATH', '')}",
        # offline: pip builds dl from the copy without an index, and the venv borrows this
        # environment's z3, sympy, numpy, setuptools and wheel through PYTHONPATH
        "PIP_NO_INDEX": "1", "PIP_NO_DEPS": "1", "PIP_NO_BUILD_ISOLATION": "0",
        "PYTHONPATH": sysconfig.get_paths()["purelib"]})
    (runner / "temp").mkdir(parents=True, exist_ok=True)
    saved, ran = [], []
    code = 0
    for step in action["runs"]["steps"]:
        if "if" in step and not _condition(step["if"], inputs):
            continue
        ran.append(step.get("name", step.get("uses", "")))
        uses = step.get("uses", "")
        if uses.startswith("actions/setup-python@"):
            assert _expand(step["with"]["python-version"], inputs, context)
            continue
        if uses.startswith("actions/cache@"):
            path = Path(_expand(step["with"]["path"], inputs, context).replace("~", str(home), 1))
            assert _expand(step["with"]["key"], inputs, context)
            if store.exists():                                   # restore
                shutil.copytree(store, path, dirs_exist_ok=True)
            saved.append(path)                                   # saved after the job
            continue
        assert "run" in step and step["shell"] == "bash", step
        script = runner / "temp" / "step.sh"
        script.write_text(step["run"])
        step_env = {**env, **{k: _expand(v, inputs, context)
                              for k, v in step.get("env", {}).items()}}
        out = subprocess.run(["bash", "--noprofile", "--norc", "-eo", "pipefail", str(script)],
                             cwd=workspace, env=step_env, capture_output=True, text=True,
                             timeout=1800)
        if out.returncode:
            code = out.returncode
            break
    for path in saved:                       # the cache's post step (it runs on failure too)
        if path.exists():
            shutil.copytree(path, store, dirs_exist_ok=True)
    return code, ran


@pytest.fixture(scope="module")
def job(tmp_path_factory, action):
    """A workspace with models (one unsafe in models/open/), the action's source, a runner."""
    base = tmp_path_factory.mktemp("job")
    source = base / "action-src"
    shutil.copytree(ROOT, source, ignore=SKIP)
    workspace = base / "workspace"
    (workspace / "models" / "open").mkdir(parents=True)
    (workspace / "models" / "a.kyx").write_text(TRUE_MODEL)
    (workspace / "models" / "b.kyx").write_text(TRUE_MODEL.replace("grows", "grows too"))
    (workspace / "models" / "open" / "bad.kyx").write_text(FALSE_MODEL)
    return {"source": source, "workspace": workspace, "runner": base / "runner",
            "store": base / "cache-store"}


def _statuses(junit: Path) -> dict:
    root = ET.parse(junit).getroot()
    return {c.get("name"): ("failed" if c.find("failure") is not None else "passed")
            for c in root.iter("testcase")}


@pytest.mark.wheel
@pytest.mark.xdist_group("action-job")
@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
@pytest.mark.skipif(os.environ.get("DL_SKIP_WHEEL_TEST") == "1", reason="DL_SKIP_WHEEL_TEST=1")
def test_the_action_runs_with_a_glob_target_and_keeps_its_cache(action, job):
    given = {"targets": "models/*.kyx", "junit": "dl.xml", "args": "--json dl.json"}
    code, ran = run_composite(action, given, job["workspace"], job["runner"], job["store"],
                              job["source"])
    assert code == 0 and any("cache" in r.lower() for r in ran), ran
    assert _statuses(job["workspace"] / "dl.xml") == {"grows": "passed", "grows too": "passed"}
    installed = list((job["runner"] / "temp" / "dl-venv").glob("lib/python*/site-packages/dl"))
    assert installed, "dl was installed into the action's venv"
    # the cached path is where dl keeps its cache: key and answers were saved ...
    assert (job["store"] / "key").exists() and (job["store"] / "answers").is_dir()
    # ... and a second job (a fresh runner) restores them: no obligation goes to z3
    code, _ = run_composite(action, given, job["workspace"], job["runner"].with_name("runner2"),
                            job["store"], job["source"])
    assert code == 0
    report = json.loads((job["workspace"] / "dl.json").read_text())
    reasons = {o["reason"] for f in report["files"] for e in f["entries"]
               for o in e["obligations"]}
    assert reasons == {"proof cache"}


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
@pytest.mark.parametrize("targets", ["models/", "models/*.kyx", "models/[ac].kyx"])
def test_the_verify_step_takes_folder_and_glob_targets(action, tmp_path, targets):
    # the shell must not expand the pattern (set -f), dl does; models/open/ stays out
    (tmp_path / "models" / "open").mkdir(parents=True)
    (tmp_path / "models" / "a.kyx").write_text(TRUE_MODEL)
    (tmp_path / "models" / "c.kyx").write_text(FALSE_MODEL)
    (tmp_path / "models" / "open" / "x.kyx").write_text(FALSE_MODEL.replace("falls", "open"))
    (tmp_path / "models" / "z.kyx").write_text(TRUE_MODEL)
    rc, junit = _run_verify_step(action, tmp_path, targets, "--no-cache")
    assert rc == 1
    names = [c.get("name") for c in ET.parse(junit).getroot().iter("testcase")]
    assert "open" not in names and "falls" in names
    assert len(names) == (2 if targets == "models/[ac].kyx" else 3)


def test_the_docs_tell_a_changed_job_to_fetch_the_history(action):
    # `--changed origin/main` in a shallow clone has no origin/main to compare with
    assert "fetch-depth: 0" in action["inputs"]["targets"]["description"]
    assert "fetch-depth: 0" in ACTION.read_text(encoding="utf-8")
