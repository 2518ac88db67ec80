"""The proof cache is never a way to get a false statement "proved": a cache shipped with an
archive (forged key in the working directory, `--cache DIR` with its own key), an edited
entry, entries copied from another user's cache, and `--recheck` with a tampered cache."""
import json
import os
import stat
from pathlib import Path

import pytest

import dl.cli as cli
from dl.arith import z3bridge
from dl.arith.cache import ProofCache, key_fields, load_user_key, user_cache_home

FALSE = """ArchiveEntry "false"
ProgramVariables Real x; End.
Problem x = 1 -> x > 5 End.
End.
"""


@pytest.fixture
def victim(tmp_path, monkeypatch):
    """The user who runs `dl verify`: a cache folder of their own, and a project folder that
    came with someone else's archive."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "victim-home"))
    project = tmp_path / "project"
    project.mkdir()
    (project / "false.kyx").write_text(FALSE)
    monkeypatch.chdir(project)
    return project


def _attacker_cache(tmp_path, monkeypatch, where: Path) -> Path:
    """What an attacker ships: run the false entry under the attacker's own key, then turn
    every stored answer into "valid" and sign it with that key (the key file is shipped too)."""
    victim_home = os.environ["XDG_CACHE_HOME"]
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "attacker-home"))
    cli.main(["verify", str(tmp_path / "project" / "false.kyx"), "-q", "--cache", str(where)])
    key = load_user_key()
    monkeypatch.setenv("XDG_CACHE_HOME", victim_home)
    forger = ProofCache(where, key=key)
    files = sorted(where.glob("*/*.json"))
    assert files, "the attacker's run stored its answers"
    for f in files:
        rec = json.loads(f.read_text())
        rec["status"], rec["counterexample"] = "valid", {}
        rec["mac"] = forger._mac(rec)
        f.write_text(json.dumps(rec))
    (where / "key").write_text(key.hex())
    return where


def _verify(*args):
    before = z3bridge.settings.asked
    code = cli.main(["verify", "false.kyx", "-q", *args])
    return code, z3bridge.settings.asked - before


def test_the_forgery_would_work_if_the_shipped_key_were_used(victim, tmp_path, monkeypatch):
    """The forged entries are well formed: under the attacker's own key they are believed
    (so the tests below fail for the right reason if the key is taken from the project)."""
    forged = _attacker_cache(tmp_path, monkeypatch, victim / ".dl-cache")
    key = bytes.fromhex((forged / "key").read_text())
    text = json.loads(next(forged.glob("*/*.json")).read_text())["obligation"]
    record = json.loads(next(forged.glob("*/*.json")).read_text())
    budget = {k: record[k] for k in ("rlimit",) if k in record}   # the oracle's budget fields
    hit = ProofCache(forged, key=key).lookup(text, z3bridge.SOLVER_NAME,
                                             z3bridge.ORACLE_VERSION, record["timeout"], **budget)
    assert hit == {"status": "valid", "counterexample": {}}


def test_a_forged_cache_in_the_working_directory_is_not_read(victim, tmp_path, monkeypatch):
    _attacker_cache(tmp_path, monkeypatch, victim / ".dl-cache")
    code, asked = _verify()
    assert code == 1 and asked >= 1           # default options: z3 is asked, entry refuted
    code, asked = _verify("--recheck")
    assert code == 1 and asked >= 1


def test_cache_dir_option_never_takes_the_key_from_the_folder(victim, tmp_path, monkeypatch):
    forged = _attacker_cache(tmp_path, monkeypatch, victim / "shipped-cache")
    code, asked = _verify("--cache", str(forged))
    assert code == 1 and asked >= 1
    # the user's own key is in the user's cache home, not in the folder
    assert (user_cache_home() / "key").is_file()
    assert bytes.fromhex((forged / "key").read_text()) != load_user_key()


def test_entries_copied_from_another_users_cache_are_ignored(victim, tmp_path, monkeypatch):
    forged = _attacker_cache(tmp_path, monkeypatch, tmp_path / "elsewhere")
    mine = user_cache_home() / "answers"
    for f in forged.glob("*/*.json"):
        (mine / f.parent.name).mkdir(parents=True, exist_ok=True)
        (mine / f.parent.name / f.name).write_text(f.read_text())
    code, asked = _verify()
    assert code == 1 and asked >= 1


@pytest.mark.parametrize("edit", ["status", "counterexample", "obligation", "version"])
def test_an_edited_entry_of_ones_own_cache_is_ignored(victim, edit):
    assert _verify()[0] == 1                   # the user's own honest answers are stored
    files = sorted((user_cache_home() / "answers").glob("*/*.json"))
    assert files
    for f in files:
        rec = json.loads(f.read_text())
        if edit == "status":
            rec["status"], rec["counterexample"] = "valid", {}
        elif edit == "counterexample":
            rec["counterexample"] = {"x": "7"}
        elif edit == "obligation":
            rec["obligation"] = "x = 1 -> x > 0"
        else:
            rec["version"] = "0.0.0"
        f.write_text(json.dumps(rec))           # the MAC is not (cannot be) recomputed
    code, asked = _verify()
    assert code == 1 and asked >= 1


def test_recheck_never_reads_even_a_validly_signed_entry(victim):
    assert _verify()[0] == 1
    key = load_user_key()
    cache = ProofCache(key=key)
    for f in sorted((user_cache_home() / "answers").glob("*/*.json")):
        rec = json.loads(f.read_text())        # what a stolen key would allow
        rec["status"], rec["counterexample"] = "valid", {}
        rec["mac"] = cache._mac(rec)
        f.write_text(json.dumps(rec))
    assert _verify()[0] == 0                    # the cache is a convenience: a stolen key forges
    code, asked = _verify("--recheck")
    assert code == 1 and asked >= 1             # --recheck asks z3 about everything
    assert _verify("--no-cache")[0] == 1


def test_the_key_is_private(victim):
    key = load_user_key()
    path = user_cache_home() / "key"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert stat.S_IMODE(user_cache_home().stat().st_mode) == 0o700
    assert load_user_key() == key               # stable across runs
    os.chmod(path, 0o666)                       # a key others can write is not a key
    assert load_user_key() != key
    assert stat.S_IMODE(path.stat().st_mode) == 0o600


def test_no_cache_is_ever_written_to_the_working_directory(victim):
    _verify()
    assert not (victim / ".dl-cache").exists()
    assert list((user_cache_home() / "answers").glob("*/*.json"))


def test_the_key_is_composed_in_one_place_and_budget_fields_are_part_of_it(tmp_path):
    cache = ProofCache(tmp_path / "c", key=b"k" * 32)
    cache.store("x >= 0", "z3", "v", 10.0, 0.1, rlimit=1000)
    assert cache.lookup("x >= 0", "z3", "v", 10.0, rlimit=1000)
    assert not cache.lookup("x >= 0", "z3", "v", 10.0, rlimit=2000)
    assert not cache.lookup("x >= 0", "z3", "v", 10.0)
    assert key_fields("x >= 0", "z3", "v", 10.0, rlimit=1)["rlimit"] == 1
    with pytest.raises(ValueError):
        key_fields("x", "z3", "v", 10.0, obligation="y")
