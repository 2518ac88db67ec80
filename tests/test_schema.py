"""The --json report schema is shipped, versioned, and not vacuous: it accepts the reports
dl writes and refuses reports that lack what a consumer relies on."""
import copy
import json

import jsonschema
import pytest

import dl.cli as cli
from conftest import validate_report
from dl.report.text import report_schema


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    d = tmp_path_factory.mktemp("r")
    model = d / "m.kyx"
    model.write_text('ArchiveEntry "ok"\nProgramVariables Real x; End.\n'
                     "Problem x>=0 -> [{x'=2}]x>=0 End.\nEnd.\n"
                     'ArchiveEntry "no"\nProgramVariables Real x; End.\n'
                     "Problem x = 1 -> x > 5 End.\nEnd.\n")
    out = d / "r.json"
    assert cli.main(["verify", str(model), "--json", str(out), "-q", "--no-cache"]) == 1
    return json.loads(out.read_text())


def test_the_schema_is_versioned_and_is_a_valid_schema():
    schema = report_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["properties"]["schema_version"] == {"const": 1}


def test_a_real_report_validates_in_both_shapes(report):
    validate_report(report)
    several = {"schema_version": 1, "files": [{k: v for k, v in report.items()
                                               if k != "schema_version"}]}
    validate_report(several)


@pytest.mark.parametrize("damage", [
    lambda r: r.pop("schema_version"),
    lambda r: r.update(schema_version=2),
    lambda r: r["entries"][0].pop("index"),
    lambda r: r["entries"][0].update(index=-1),
    lambda r: r["entries"][0].update(status="probably"),
    lambda r: r["entries"][0].pop("problem_sha256"),
    lambda r: r["entries"][0].update(problem_sha256="abc"),
    lambda r: r["entries"][0]["obligations"][0].update(status="maybe"),
    lambda r: r.pop("entries"),
    lambda r: r.update(files=[]),
])
def test_a_damaged_report_is_refused(report, damage):
    bad = copy.deepcopy(report)
    damage(bad)
    with pytest.raises(jsonschema.ValidationError):
        validate_report(bad)


def test_unknown_fields_are_allowed_for_forward_compatibility(report):
    more = copy.deepcopy(report)
    more["entries"][0]["certificate"] = {"kind": "future"}
    validate_report(more)
