"""Shards of one plan are run by one dl: a shard report written by another build of dl (an
artifact of an earlier pipeline, before a fix of dl) is not a shard of this run's plan, even
for the same files with the same contents, and ``dl report merge`` refuses the mix."""
import pytest

import dl.cli as cli
from dl.pipeline import locate

PROVED = 'ArchiveEntry "p"\nProgramVariables Real x; End.\nProblem x > 1 -> x > 0 End.\nEnd.\n'
OTHER = 'ArchiveEntry "q"\nProgramVariables Real x; End.\nProblem x > 2 -> x > 0 End.\nEnd.\n'


def _shard(tmp_path, k: int):
    out = tmp_path / f"s{k}.json"
    assert cli.main(["verify", "m.kyx", "--shard", f"{k}/2", "--json", str(out), "-q",
                     "--no-cache"]) == 0
    return out


def _merge(paths, tmp_path) -> int:
    return cli.main(["report", "merge", *map(str, paths), "-o", str(tmp_path / "all.json")])


@pytest.fixture
def model(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "m.kyx").write_text(PROVED + OTHER)


def test_shards_of_one_build_merge(model, tmp_path):
    assert _merge([_shard(tmp_path, 1), _shard(tmp_path, 2)], tmp_path) == 0


def test_a_shard_of_another_build_of_dl_is_refused(model, tmp_path, monkeypatch):
    first = _shard(tmp_path, 1)
    monkeypatch.setattr(locate, "package_digest", lambda: "another build of dl",
                        raising=False)
    second = _shard(tmp_path, 2)
    assert _merge([first, second], tmp_path) == 2
