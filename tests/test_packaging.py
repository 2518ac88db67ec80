"""The package a user installs: the built wheel (and sdist) carry the paper's models, proofs
and the report schema, and a fresh venv with the wheel runs `dl verify intermediate` from an
empty directory.

What these tests check is that the wheel carries the code, models and proofs: the default run
installs the wheel with ``--no-deps`` into a fresh venv that sees this environment's z3, sympy
and numpy through a ``.pth`` file (no download, no reinstall), and checks that the wheel's
metadata declares those dependencies.  The full install that resolves the dependencies from
the package index (needs PyPI) is the ``with-deps`` case, a long campaign (``-m slow``).
Where a wheel cannot be built, deselect them with ``-m "not wheel"`` or set
``DL_SKIP_WHEEL_TEST=1``; CI runs them.
"""
import json
import os
import shutil
import subprocess
import sys
import tarfile
import venv
import zipfile
from pathlib import Path

import pytest

from conftest import validate_report

ROOT = Path(__file__).resolve().parent.parent

pytestmark = [
    pytest.mark.wheel,
    # one worker builds the wheel once for every test of the module (``--dist loadgroup``)
    pytest.mark.xdist_group("wheel"),
    pytest.mark.skipif(os.environ.get("DL_SKIP_WHEEL_TEST") == "1",
                       reason="DL_SKIP_WHEEL_TEST=1: building/installing the wheel is skipped"),
]

SKIP = shutil.ignore_patterns(".venv", ".git", "build", "dist", "*.egg-info", "__pycache__",
                              ".pytest_cache", ".hypothesis", ".dl-cache", "dl-traces")


def _shipped() -> list[str]:
    """Every model and proof file of the repository, as it must appear in the package."""
    out = [f"dl/_bundled/models/{p.relative_to(ROOT / 'models').as_posix()}"
           for p in (ROOT / "models").rglob("*") if p.is_file()]
    out += [f"dl/_bundled/proofs/{p.name}" for p in (ROOT / "proofs").glob("*.py")]
    return sorted(out + ["dl/report/schema/report-v1.json", "dl/__main__.py", "dl/cli.py"])


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """Build the wheel from a copy of the source tree (a build writes build/ and *.egg-info
    beside the sources; the checkout stays clean)."""
    src = tmp_path_factory.mktemp("src") / "dl-verify"
    shutil.copytree(ROOT, src, ignore=SKIP)
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                           "--no-build-isolation", "-q", "-w", str(out), str(src)],
                          capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (whl,) = out.glob("dl_verify-*.whl")
    return whl


def test_the_wheel_carries_models_proofs_and_schema(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    missing = [n for n in _shipped() if n not in names]
    assert not missing, missing
    # the top-level folders stay folders of the repository, not top-level packages
    assert not any(n.startswith(("models/", "proofs/")) for n in names)
    # no top-level module: a user's own cli.py must not be shadowed by ours, nor shadow it
    assert not [n for n in names if "/" not in n and n.endswith(".py")]


def test_the_sdist_carries_models_and_proofs(tmp_path):
    pytest.importorskip("build")
    src = tmp_path / "dl-verify"
    shutil.copytree(ROOT, src, ignore=SKIP)
    proc = subprocess.run([sys.executable, "-m", "build", "--sdist", "--no-isolation",
                           "-o", str(tmp_path / "dist"), str(src)],
                          capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (sdist,) = (tmp_path / "dist").glob("dl[-_]verify-*.tar.gz")
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    for p in [*(ROOT / "models").rglob("*.kyx"), *(ROOT / "proofs").glob("*.py")]:
        assert p.relative_to(ROOT).as_posix() in names
    assert {"setup.py", "pyproject.toml", "dl/report/schema/report-v1.json"} <= names


def _dependencies_of(requirements: list[str]) -> set[str]:
    """The distribution names of requirement strings (``z3-solver==5.4.1.0`` -> ``z3-solver``)."""
    import re
    return {re.split(r"[ ;<>=!~\[]", r.strip(), maxsplit=1)[0].lower() for r in requirements}


def test_the_wheel_declares_the_projects_dependencies(wheel):
    """The no-deps install below borrows z3/sympy/numpy: the wheel itself must still ask for
    them (with the pins of pyproject.toml), or a real install would lack them."""
    import email
    try:
        import tomllib
    except ImportError:                      # Python 3.10
        tomllib = pytest.importorskip("tomli")
    (meta,) = [n for n in zipfile.ZipFile(wheel).namelist() if n.endswith(".dist-info/METADATA")]
    declared = email.message_from_bytes(zipfile.ZipFile(wheel).read(meta)).get_all("Requires-Dist")
    declared = [d for d in declared or [] if "extra ==" not in d]
    wanted = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    assert _dependencies_of(declared) == _dependencies_of(wanted) == {"sympy", "z3-solver", "numpy"}
    assert sorted(d.replace(" ", "") for d in declared) == sorted(w.replace(" ", "") for w in wanted)


def _fresh_venv_with(wheel, env_dir: Path, with_deps: bool) -> Path:
    """A new venv holding the wheel; returns its python.  Without ``with_deps`` the venv has no
    pip of its own (this environment's pip installs into it, ``--no-deps``, from the wheel file
    only) and a ``.pth`` file appends this environment's site-packages to its path, so the
    dependencies come from here while ``dl`` itself comes from the venv's own site-packages
    (a path line in a .pth file is only appended to sys.path: the .pth files of the folder it
    names -- among them this checkout's editable install -- are not run)."""
    import sysconfig
    venv.EnvBuilder(with_pip=with_deps).create(env_dir)
    python = env_dir / ("Scripts" if os.name == "nt" else "bin") / "python"
    if with_deps:
        cmd = [str(python), "-m", "pip", "install", "-q", str(wheel)]
    else:
        cmd = [sys.executable, "-m", "pip", "--python", str(python), "install", "-q",
               "--no-deps", "--no-index", str(wheel)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    if not with_deps:
        purelib = subprocess.run([str(python), "-c", "import sysconfig; "
                                  "print(sysconfig.get_paths()['purelib'])"],
                                 capture_output=True, text=True, check=True).stdout.strip()
        here = dict.fromkeys([sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]])
        Path(purelib, "_dl_test_borrowed_deps.pth").write_text("\n".join(here) + "\n")
    return python


@pytest.mark.parametrize("with_deps", [
    pytest.param(False, id="no-deps"),
    pytest.param(True, id="with-deps", marks=pytest.mark.slow),   # downloads z3/sympy/numpy
])
def test_a_fresh_venv_with_only_the_wheel_verifies_intermediate_from_an_empty_dir(
        wheel, tmp_path, with_deps):
    env_dir = tmp_path / "venv"
    python = _fresh_venv_with(wheel, env_dir, with_deps)
    bindir = python.parent
    empty = tmp_path / "empty"
    empty.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache-home")
    # the dl that runs is the wheel's, installed in the venv, not this checkout
    where = subprocess.run([str(python), "-c", "import dl, dl.cli; print(dl.__file__); "
                            "print(dl.cli.__file__)"], cwd=empty, env=env,
                           capture_output=True, text=True, timeout=600)
    assert where.returncode == 0, where.stderr
    for f in where.stdout.split():
        assert Path(f).resolve().is_relative_to(env_dir.resolve()), f
    run = subprocess.run([str(bindir / "dl"), "verify", "intermediate", "--json", "r.json"],
                         cwd=empty, env=env, capture_output=True, text=True, timeout=3600)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "PROVED" in run.stdout
    doc = validate_report(json.loads((empty / "r.json").read_text()))
    assert doc["entries"][0]["status"] == "proved"
    assert "site-packages" in doc["file"] and "_bundled" in doc["file"]
    # the installed package is the one that ran, and python -m dl is dl
    version = subprocess.run([str(python), "-m", "dl", "--version"], cwd=empty, env=env,
                             capture_output=True, text=True, timeout=600)
    assert version.returncode == 0 and "z3 " in version.stdout and "sympy " in version.stdout
    # the schema the installed package ships is the one the tests validate against
    shipped = subprocess.run([str(python), "-c", "import json; from dl.report.text import "
                              "report_schema; print(json.dumps(report_schema()))"],
                             cwd=empty, env=env, capture_output=True, text=True, timeout=600)
    from dl.report.text import report_schema
    assert json.loads(shipped.stdout) == report_schema()
    # nothing was written into the working directory but the report
    assert sorted(p.name for p in empty.iterdir()) == ["r.json"]
    # a user's own cli.py in the working directory does not replace dl's command line
    (empty / "cli.py").write_text("raise SystemExit('the user cli ran')\n")
    mine = subprocess.run([str(python), "-m", "dl", "--version"], cwd=empty, env=env,
                          capture_output=True, text=True, timeout=600)
    assert mine.returncode == 0 and "z3 " in mine.stdout, mine.stdout + mine.stderr
