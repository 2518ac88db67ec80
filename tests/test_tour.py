"""docs/tour.ipynb runs from top to bottom in a local kernel, and is committed without outputs."""
from pathlib import Path

import pytest

# nbformat, nbclient and ipykernel are imported (or the test skipped) where they are used, not
# at collection: every xdist worker collects this file, one runs it
pytestmark = pytest.mark.xdist_group("tour")

ROOT = Path(__file__).resolve().parent.parent
TOUR = ROOT / "docs" / "tour.ipynb"


def _outputs(cell) -> list:
    return cell.get("outputs", [])


def test_tour_is_committed_without_outputs():
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(TOUR, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code
    for c in code:
        assert _outputs(c) == [] and c.get("execution_count") is None, c.source[:60]


@pytest.fixture(scope="module")
def executed():
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    nb = nbformat.read(TOUR, as_version=4)
    # No wall-clock verdict: a generous cap only so a hung kernel cannot hang the suite.
    client = nbclient.NotebookClient(nb, timeout=1800, kernel_name="python3",
                                     resources={"metadata": {"path": str(ROOT / "docs")}})
    client.execute()             # raises CellExecutionError on any error in a cell
    return nb


def _texts(nb, mime: str) -> list[str]:
    out = []
    for c in nb.cells:
        for o in _outputs(c):
            if o.get("output_type") == "stream":
                if mime == "stream":
                    out.append(o.get("text", ""))
            elif mime in o.get("data", {}):
                out.append(o["data"][mime])
    return out


def test_tour_shows_math_proof_explanation_plots_and_a_counterexample(executed):
    latex = _texts(executed, "text/latex")
    html = _texts(executed, "text/html")
    images = _texts(executed, "image/png")
    stream = "".join(_texts(executed, "stream"))
    assert any("\\mathit{minfd}" in t for t in latex)           # formulas as math
    assert "proved by proof script simple1.py" in stream        # the model proves
    assert "open\n" in stream                                   # the mutant does not
    assert any("<table>" in t and "counterexample" in t for t in html)  # obligations tables
    assert sum('class="dl-explain"' in t for t in html) == 2   # the explain page, twice
    assert len(images) == 2                                     # a safe plot and the mutant's
    assert "violation at t =" in stream
