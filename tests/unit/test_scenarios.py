import pytest

from benchmarks.cli import main
from scenarios.model import catalogue_path, load_catalogue, scenario_from_dict
from core.errors import WheelsimError


def test_catalogues_load():
    t1 = load_catalogue(catalogue_path("table1"))
    assert len(t1) == 21
    assert [s.table_row for s in t1] == list(range(1, 22))
    assert all(s.paper is not None for s in t1)
    assert sum(s.frames for s in t1) == 450  # the paper's frame counts
    neg = load_catalogue(catalogue_path("negatives"))
    assert {s.expect_ramp for s in neg} == {True, False}


def test_error_names_file_and_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenarios:\n  - id: x\n    structure: {kind: ramp, ramps: [{slope_deg: 99, run_m: 2}]}\n")
    with pytest.raises(WheelsimError) as e:
        load_catalogue(bad)
    msg = str(e.value)
    assert "bad.yaml" in msg and "structure.ramps.0.slope_deg" in msg and "less than 45" in msg


def test_unknown_field_and_missing_file(tmp_path):
    with pytest.raises(WheelsimError, match="viewpoint.distanse_m"):
        scenario_from_dict({"id": "x", "structure": {"kind": "flat"}, "viewpoint": {"distanse_m": 1}}, "t")
    with pytest.raises(WheelsimError, match="cannot read"):
        load_catalogue(tmp_path / "nope.yaml")


def test_ramp_needs_one_of_slope_or_rise():
    with pytest.raises(WheelsimError, match="exactly one of slope_deg or rise_m"):
        scenario_from_dict({"id": "x", "structure": {"kind": "ramp", "ramps": [{"run_m": 2}]}})


def test_cli_exit_code_2_on_bad_yaml(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenarios: [{id: 'has space', structure: {kind: flat}}]\n")
    assert main(["scenarios", str(bad), "--validate"]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "field 'scenarios.0.id'" in err
    assert main(["scenarios", "table1", "--validate"]) == 0
