"""``dl serve``: the web app through Starlette's TestClient (no network, no browser).

The app only forwards to the pipeline: a broken variant of intermediate (one conjunct of the
proof script's INVARIANT weakened in the page) is open with a counterexample, the script's own
invariant is proved, and the second check says which obligations changed.  Who may talk to it (localhost, the token),
bad input (the reader's line:col), and that nothing is written unless Save is pressed.
"""
from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("starlette")
pytest.importorskip("httpx")

from starlette.testclient import TestClient  # noqa: E402

from dl.serve.app import create_app  # noqa: E402
from dl.serve import command  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "intermediate.kyx"
PROOF = ROOT / "proofs" / "intermediate.py"
TEXT = MODEL.read_text(encoding="utf-8")


def invariant() -> str:
    from dl.verify import load_proof_module
    return load_proof_module(PROOF).INVARIANT


def weakened() -> str:
    """The script's loop invariant with one conjunct weakened: ldx^2+ldy^2<=1."""
    inv = invariant()
    assert inv.count("ldx^2+ldy^2=1") == 1
    return inv.replace("ldx^2+ldy^2=1", "ldx^2+ldy^2<=1")


@pytest.fixture()
def client(tmp_path):
    app = create_app(MODEL, PROOF, token="t0ken", cache_dir=str(tmp_path / "cache"))
    with TestClient(app, base_url="http://127.0.0.1") as c:
        c.headers["X-DL-Token"] = "t0ken"
        yield c


def test_the_page_is_self_contained(client):
    r = client.get("/?token=t0ken")
    assert r.status_code == 200
    page = r.text
    assert "<textarea" in page and 'id="check"' in page
    for outside in ("http://", "https://", "//cdn", "<link", "src="):
        assert outside not in page, outside
    assert "default-src 'none'" in r.headers["content-security-policy"]


def test_the_model_and_the_scripts_formulas_are_shown(client):
    m = client.get("/api/model").json()
    assert m["name"] == "intermediate" and m["text"] == TEXT
    assert m["proof"].endswith("intermediate.py")
    assert {"name": "INVARIANT", "text": invariant()} in m["formulas"]


def test_a_weakened_invariant_is_open_then_fixed_it_is_proved(client):
    broken = client.post("/api/check", json={"text": TEXT,
                                             "formulas": {"INVARIANT": weakened()}}).json()
    (entry,) = broken["entries"]
    assert entry["status"] == "open"
    assert entry["method"] == "proof script intermediate.py"
    failing = [o for o in entry["obligations"] if o["status"] != "proved"]
    assert failing and "cut 1" in failing[0]["label"]
    assert failing[0]["counterexample"]          # exact values, checked by the pipeline
    assert broken["errors"] == []

    fixed = client.post("/api/check", json={"text": TEXT,
                                            "formulas": {"INVARIANT": invariant()}}).json()
    (entry,) = fixed["entries"]
    assert entry["status"] == "proved", entry["message"]
    assert failing[0]["label"] in entry["changed"]
    o = next(o for o in entry["obligations"] if o["label"] == failing[0]["label"])
    assert (o["before"], o["status"]) == ("open", "proved")
    # the weakened conjunct's own obligation is gone with it
    assert any("ldx^2 + ldy^2 <= 1" in g for g in entry["gone"])


def test_an_invariant_the_initial_state_does_not_give_fails_at_init(client):
    red = client.post("/api/check", json={"text": TEXT, "formulas": {
        "INVARIANT": invariant() + " & T>=1"}}).json()
    (entry,) = red["entries"]
    assert entry["status"] == "open"
    init = next(o for o in entry["obligations"] if o["label"].startswith("Init"))
    assert init["status"] != "proved" and init["counterexample"]["T"] == "1/2"
    # the script's file on disk is untouched: the next check without edits is proved
    green = client.post("/api/check", json={"text": TEXT}).json()
    assert green["entries"][0]["status"] == "proved"
    assert PROOF.read_text(encoding="utf-8").count("T>=1") == 0


def test_a_formula_that_does_not_parse_says_where_and_nothing_runs(client):
    doc = client.post("/api/check", json={"text": TEXT, "formulas": {
        "INVARIANT": "A>0 & B>= & T>0"}}).json()
    (error,) = doc["errors"]
    assert error["field"] == "INVARIANT" and error["line"] == 1 and error["col"] > 0
    assert error["message"].startswith(f"INVARIANT:1:{error['col']}: ")
    assert doc["entries"] == []
    doc = client.post("/api/check", json={"text": TEXT, "formulas": {"NOPE": "x>0"}}).json()
    assert doc["errors"][0]["field"] == "NOPE" and doc["entries"] == []


def test_annotations_are_found_by_tokens():
    from dl.serve.fields import annotations
    text = ('Problem x>=0 -> [{x:=x+1; /* @invariant(no) */ {x\'=1} @invariant(x>=0, (x+1)>0)}* '
            '@invariant(x >= 0)]x>=0 End.')
    found = annotations(text)
    assert [f.text for f in found] == ["x>=0, (x+1)>0", "x >= 0"]
    assert found[1].label.startswith("@invariant of the loop")


def test_parse_errors_come_with_the_readers_line_and_col(client):
    text = TEXT.replace("lv'=la,", "lv'=la,,")
    doc = client.post("/api/check", json={"text": text}).json()
    (error,) = doc["errors"]
    line = next(i for i, s in enumerate(text.splitlines(), 1) if "lv'=la,," in s)
    assert error["line"] == line and error["col"] > 0
    assert error["message"].startswith(f"{command_shown()}:{line}:{error['col']}: ")
    assert doc["entries"][0]["status"] == "error"
    whole = client.post("/api/check", json={"text": "garbage"}).json()
    assert whole["errors"][0]["line"] == 1 and whole["errors"][0]["col"] == 1
    assert "dl-serve-" not in whole["errors"][0]["message"]   # never the temporary path


def command_shown() -> str:
    from dl.serve.check import _shown
    return _shown(MODEL)


def test_nothing_is_written_unless_saved(tmp_path):
    model = tmp_path / "models" / "m.kyx"
    model.parent.mkdir()
    original = "ArchiveEntry \"x\"\nProblem x>0 -> [x:=x+1;]x>0 End.\nEnd.\n"
    model.write_text(original, encoding="utf-8")
    app = create_app(model, None, token="t", cache_dir=str(tmp_path / "cache"))
    with TestClient(app, base_url="http://127.0.0.1", headers={"X-DL-Token": "t"}) as c:
        edited = original.replace("x+1", "x-1")
        doc = c.post("/api/check", json={"text": edited}).json()
        assert doc["entries"][0]["status"] != "proved"
        assert model.read_text(encoding="utf-8") == original
        assert c.post("/api/save", json={"text": edited}).status_code == 200
        assert model.read_text(encoding="utf-8") == edited


@pytest.mark.parametrize("host", ["evil.example", "evil.example:80", "127.0.0.2",
                                  "localhost.evil.example"])
def test_other_hosts_are_refused(client, host):
    assert client.get("/api/model", headers={"Host": host}).status_code == 403


def test_the_token_is_required(client):
    assert client.get("/api/model", headers={"X-DL-Token": "wrong"}).status_code == 403
    assert client.get("/?token=wrong").status_code == 403
    assert client.post("/api/check", json={"text": "x"},
                       headers={"X-DL-Token": ""}).status_code == 403
    assert client.post("/api/save", json={"text": "x"},
                       headers={"X-DL-Token": "wrong"}).status_code == 403


def test_a_check_while_one_runs_is_refused(client):
    explorer = client.app.state.explorer
    assert explorer.busy.acquire(blocking=False)
    try:
        r = client.post("/api/check", json={"text": TEXT})
        assert r.status_code == 409
    finally:
        explorer.busy.release()


def test_bad_requests(client):
    assert client.post("/api/check", content=b"not json").status_code == 400
    assert client.post("/api/check", json={"text": 3}).status_code == 413
    assert client.post("/api/check", json={"text": "x" * 1_000_001}).status_code == 413
    assert client.post("/api/open", json={"name": "/etc/passwd"}).status_code == 404


def test_only_loopback_addresses_are_accepted(capsys):
    from dl.cli import main
    assert main(["serve", "intermediate", "--host", "0.0.0.0"]) == 2
    assert "loopback only" in capsys.readouterr().err
    assert main(["serve", "no_such_model"]) == 2
    assert command.LOOPBACK == ("127.0.0.1", "localhost", "::1")


# ───────────────────────── stepping rule by rule ─────────────────────────

SMALL = "ArchiveEntry \"s\"\nProblem x>0 -> [x:=x+1;]x>0 End.\nEnd.\n"


@pytest.fixture()
def small(tmp_path):
    model = tmp_path / "s.kyx"
    model.write_text(SMALL, encoding="utf-8")
    app = create_app(model, None, token="t", cache_dir=str(tmp_path / "cache"))
    with TestClient(app, base_url="http://127.0.0.1", headers={"X-DL-Token": "t"}) as c:
        yield c


def test_stepping_applies_kernel_rules_until_no_subgoal_is_left(small):
    st = small.post("/api/step/start", json={"text": SMALL, "index": 0}).json()
    assert st["subgoals"] == [{"ante": [], "succ": [{"pos": 1, "text": "x > 0 -> [x := x + 1;]x > 0"}]}]
    rules = small.post("/api/step/rules", json={"goal": 0, "pos": 1}).json()["rules"]
    implyR = next(r for r in rules if r["rule"] == "implyR")
    assert implyR["premises"] == [{"ante": [{"pos": -1, "text": "x > 0"}],
                                   "succ": [{"pos": 1, "text": "[x := x + 1;]x > 0"}]}]
    assert "andR" not in [r["rule"] for r in rules]           # only the rules that apply
    st = small.post("/api/step/apply", json={"goal": 0, "rule": "implyR", "pos": 1}).json()
    st = small.post("/api/step/apply", json={"goal": 0, "rule": "assignb", "pos": 1}).json()
    assert st["subgoals"][0]["succ"][0]["text"] == "x + 1 > 0"
    st = small.post("/api/step/apply", json={"goal": 0, "rule": "qe"}).json()
    assert st["closed"] and st["subgoals"] == [] and st["steps"] == 3
    st = small.post("/api/step/undo", json={}).json()
    assert not st["closed"] and len(st["subgoals"]) == 1


def test_stepping_refuses_what_the_kernel_refuses(small):
    small.post("/api/step/start", json={"text": SMALL, "index": 0})
    r = small.post("/api/step/apply", json={"goal": 0, "rule": "andR", "pos": 1})
    assert r.status_code == 422 and "position 1" in r.json()["message"]
    r = small.post("/api/step/apply", json={"goal": 0, "rule": "qe"})
    assert r.status_code == 422             # [x:=x+1]x>0 is not arithmetic: nothing closed
    r = small.post("/api/step/apply", json={"goal": 0, "rule": "loop", "pos": 1,
                                            "formula": "x >"})
    assert r.status_code == 422 and (r.json()["line"], r.json()["col"]) == (1, 4)
    assert small.post("/api/step/apply", json={"goal": 7, "rule": "implyR",
                                               "pos": 1}).status_code == 422
    assert small.post("/api/step/apply", json={"goal": 0, "rule": "qe_admit",
                                               "pos": 1}).status_code == 422
    st = small.post("/api/step/undo", json={}).json()
    assert st["steps"] == 0 and len(st["subgoals"]) == 1        # nothing was applied


def test_stepping_a_text_that_does_not_parse_says_where(small):
    r = small.post("/api/step/start", json={"text": "garbage", "index": 0})
    assert r.status_code == 422 and ":1:1: " in r.json()["message"]
    assert small.post("/api/step/rules", json={"goal": 0, "pos": 1}).status_code == 409


def test_stepping_intermediate_with_the_papers_invariant(client):
    text = TEXT
    client.post("/api/step/start", json={"text": text, "index": 0})
    client.post("/api/step/apply", json={"goal": 0, "rule": "implyR", "pos": 1})
    inv = ("A>0 & B>0 & T>0 & minr>0 & minfd>0 & maxfd>minfd & ldy>=0 & lv>=0 & "
           "ldx^2+ldy^2=1 & ly-fy>=minfd & (lx-fx)^2+(ly-minfd-fy)^2<=(maxfd-minfd)^2")
    st = client.post("/api/step/apply", json={"goal": 0, "rule": "loop", "pos": 1,
                                              "formula": inv}).json()
    assert len(st["subgoals"]) == 3                        # Init, Step, Post
    st = client.post("/api/step/apply", json={"goal": 0, "rule": "qe"}).json()
    assert len(st["subgoals"]) == 2                        # Init is real arithmetic
