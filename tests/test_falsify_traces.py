"""`--falsify DIR` keeps every trace: one file per (file, entry position), and the message
prints the whole replay command (model, entry, trace), which replays the certified run."""
import re
import shlex
from pathlib import Path

import dl.cli as cli
from dl import gate
from dl.sim.simulate import Trace

FALSE = "x >= 0 -> [{x' = -1}] x >= 0"     # a certified run refutes it


def _entry(name: str, problem: str = FALSE) -> str:
    return f'ArchiveEntry "{name}"\nProgramVariables Real x; End.\nProblem {problem} End.\nEnd.\n'


def _traces_of(results) -> dict:
    out = {}
    for r in results:
        for e in r.entries:
            assert e.status == "refuted", e.message
            (path,) = re.findall(r"trace saved to (\S+)", e.message)
            out[(r.file, e.index)] = path
    return out


def test_entries_whose_names_differ_only_in_punctuation_keep_their_own_traces(tmp_path):
    model = tmp_path / "m.kyx"
    # "a-b" and "a_b" once gave one file name: the first entry's message pointed at the
    # second entry's trace
    model.write_text(_entry("a-b") + _entry("a_b", "x >= 1 -> [{x' = -2}] x >= 1"))
    items, errors = gate.plan([str(model)])
    traces = _traces_of(gate.run(items, errors, falsify_dir=str(tmp_path / "tr")))
    assert len(set(traces.values())) == 2
    assert sorted(p.name for p in (tmp_path / "tr").iterdir()) == \
        sorted(p.rsplit("/", 1)[-1] for p in traces.values())
    for i in (0, 1):                       # each is a trace of its own entry
        assert Trace.load(traces[(items[0].model, i)]).certified


def test_two_files_entries_of_one_name_keep_their_own_traces(tmp_path):
    one, two = tmp_path / "one" / "m.kyx", tmp_path / "two" / "m.kyx"
    for p in (one, two):
        p.parent.mkdir()
        p.write_text(_entry("same"))
    items, errors = gate.plan([str(one), str(two)])
    traces = _traces_of(gate.run(items, errors, falsify_dir=str(tmp_path / "tr")))
    assert len(set(traces.values())) == 2 and len(list((tmp_path / "tr").iterdir())) == 2


def test_the_printed_replay_command_is_complete_and_replays(tmp_path, capsys):
    model = tmp_path / "it's a model.kyx"           # a name the shell must quote
    model.write_text(_entry("x falls; y"))
    code = cli.main(["verify", str(model), "--falsify", str(tmp_path / "tr"), "-q",
                     "--no-cache"])
    out = capsys.readouterr().out
    assert code == 1
    (command,) = re.findall(r"replay: (dl simulate .*?)\)$", out, re.M)
    argv = shlex.split(command)
    assert argv[:2] == ["dl", "simulate"] and Path(argv[2]).resolve() == model.resolve()
    assert argv[argv.index("--entry") + 1] == "x falls; y"
    assert cli.main(argv[1:]) == 1                   # 1: the certified violation again
