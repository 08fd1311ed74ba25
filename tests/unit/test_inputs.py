"""Every bad input of issue 10 is one clear error (file/field named, exit 2, no traceback): one test each."""

import math
import os
import time

import numpy as np
import pandas as pd
import pytest

from benchmarks.cli import main
from core.errors import WheelsimError
from core.io_readers import load_yaml, read_intrinsics_yaml, read_up_from_yaml
from scenarios.model import catalogue_path, load_catalogue

OK_SCENARIO = "{id: s1, structure: {kind: flat}, obstacles: [{kind: box, x_m: 2.0, y_m: 0.0}]}"


def _cat(tmp_path, text, name="cat.yaml"):
    p = tmp_path / name
    p.write_text(text) if isinstance(text, str) else p.write_bytes(text)
    return p


def _validate(p, capsys):
    rc = main(["scenarios", str(p), "--validate"])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, err


def test_binary_scenario_file(tmp_path, capsys):
    p = _cat(tmp_path, bytes(range(256)) * 4)
    rc, err = _validate(p, capsys)
    assert rc == 2 and "cat.yaml" in err and "binary" in err
    q = _cat(tmp_path, "scenarios: [{id: \xe9}]".encode("latin-1"), "latin.yaml")
    with pytest.raises(WheelsimError, match="not UTF-8"):
        load_catalogue(q)


def test_billion_laughs_is_refused_fast_and_not_printed(tmp_path, capsys):
    lines = ['a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, 10):
        lines.append(f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 10) + "]")
    lines.append("scenarios: [{id: x, structure: {kind: flat}, description: *a9}]")
    p = _cat(tmp_path, "\n".join(lines))
    t0 = time.perf_counter()
    rc, err = _validate(p, capsys)
    assert time.perf_counter() - t0 < 5.0
    assert rc == 2 and "too large after expanding aliases" in err and len(err) < 600 and "lol" not in err


def test_oversized_and_recursive_yaml(tmp_path):
    with pytest.raises(WheelsimError, match="at most"):
        load_yaml(_cat(tmp_path, "a: " + "x" * 100, "big.yaml"), max_bytes=50)
    with pytest.raises(WheelsimError, match="recursive YAML alias"):
        load_yaml(_cat(tmp_path, "a: &x [1, *x]\n", "rec.yaml"))


@pytest.mark.parametrize("obstacle, field", [
    ("{kind: box, x_m: .nan, y_m: 0}", "obstacles.0.x_m"),
    ("{kind: box, x_m: 1, y_m: 0, size_m: [-1, 0, 1e9]}", "obstacles.0.size_m.0"),
    ("{kind: box, x_m: 1, y_m: 0, colour: [.inf, 0.5, 0.5]}", "obstacles.0.colour.0"),
])
def test_non_finite_and_out_of_range_obstacle_values(tmp_path, capsys, obstacle, field):
    p = _cat(tmp_path, f"scenarios: [{{id: s, structure: {{kind: flat}}, obstacles: [{obstacle}]}}]\n")
    rc, err = _validate(p, capsys)
    assert rc == 2 and f"field 'scenarios.0.{field}'" in err


def test_obstacle_size_checks_every_axis(tmp_path):
    p = _cat(tmp_path, "scenarios: [{id: s, structure: {kind: flat}, obstacles: [{kind: box, x_m: 1, y_m: 0, "
                       "size_m: [-1, 0, 1e9]}]}]\n")
    with pytest.raises(WheelsimError) as e:
        load_catalogue(p)
    msg = str(e.value)
    assert all(f"size_m.{i}" in msg for i in range(3))


def test_stairs_infinite_yaw(tmp_path, capsys):
    p = _cat(tmp_path, "scenarios: [{id: s, structure: {kind: stairs, stairs: {yaw_deg: .inf}}}]\n")
    rc, err = _validate(p, capsys)
    assert rc == 2 and "structure.stairs.yaw_deg" in err


@pytest.mark.parametrize("field", ["seed: true", "frames: false", "table_row: true"])
def test_booleans_are_not_numbers(tmp_path, capsys, field):
    p = _cat(tmp_path, f"scenarios: [{{id: s, structure: {{kind: flat}}, {field}}}]\n")
    rc, err = _validate(p, capsys)
    assert rc == 2 and f"field '{field.split(':')[0]}'" in err and "boolean" in err


def test_duplicate_yaml_keys(tmp_path, capsys):
    p = _cat(tmp_path, "scenarios:\n  - id: s\n    seed: 1\n    seed: 2\n    structure: {kind: flat}\n")
    rc, err = _validate(p, capsys)
    assert rc == 2 and "duplicate key 'seed'" in err and "lines 3 and 4" in err


def test_merge_keys_with_overrides_are_not_duplicates():
    assert len(load_catalogue(catalogue_path("table1"))) == 21  # uses {<<: *anchor, direction: ...}


def test_empty_scenarios_list(tmp_path, capsys):
    rc, err = _validate(_cat(tmp_path, "scenarios: []\n"), capsys)
    assert rc == 2 and "field 'scenarios'" in err


def test_long_inputs_are_not_printed_whole(tmp_path, capsys):
    p = _cat(tmp_path, "scenarios: [{id: s, structure: {kind: flat}, frames: '" + "9" * 5000 + "'}]\n")
    rc, err = _validate(p, capsys)
    assert rc == 2 and len(err) < 800


# ------------------------------------------------------------------------------ intrinsics YAML
@pytest.mark.parametrize("text, what", [
    ("width: abc\nheight: 480\nK: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n", "field width"),
    ("width: .inf\nheight: 480\nK: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n", "field width"),
    ("width: 640\nheight: 480\nK: [a, 0, 320, 0, 500, 240, 0, 0, 1]\n", "field K"),
    ("width: 640\nheight: 480\nK: [.nan, 0, 320, 0, 500, 240, 0, 0, 1]\n", "field K"),
    ("!!python/object/apply:os.system ['echo hi']\n", "not valid YAML"),
    ("width: [640\n", "not valid YAML"),
    (b"\x89PNG\r\n\x1a\n\x00\x00", "binary"),
])
def test_bad_intrinsics_yaml(tmp_path, text, what):
    p = _cat(tmp_path, text, "intr.yaml")
    with pytest.raises(WheelsimError, match=what) as e:
        read_intrinsics_yaml(p)
    assert "intr.yaml" in str(e.value)


@pytest.mark.parametrize("up", ["[a, b, c]", "[1, 2]", "[.nan, 0, 1]", "[0, 0, 0]", "[true, 0, 1]", "abc"])
def test_bad_up_cam(tmp_path, up):
    p = _cat(tmp_path, f"width: 640\nheight: 480\nK: [500, 0, 320, 0, 500, 240, 0, 0, 1]\nup_cam: {up}\n", "intr.yaml")
    with pytest.raises(WheelsimError, match="field up_cam"):
        read_up_from_yaml(p)
    good = _cat(tmp_path, "up_cam: [0, -1, 0]\n", "good.yaml")
    np.testing.assert_array_equal(read_up_from_yaml(good), [0, -1, 0])


# ------------------------------------------------------------------------------ table1 arguments
@pytest.mark.parametrize("scale", ["nan", "inf", "1e9", "0", "-1"])
def test_frames_scale_is_bounded(tmp_path, capsys, scale):
    assert main(["table1", "--out", str(tmp_path / "r"), "--frames-scale", scale, "--no-progress"]) == 2
    assert "--frames-scale" in capsys.readouterr().err


def test_out_that_is_a_file_or_under_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("keep me")
    for out in (f, f / "sub"):
        assert main(["table1", "--out", str(out), "--no-progress"]) == 2
        assert "--out" in capsys.readouterr().err
    assert f.read_text() == "keep me"  # nothing earlier lost


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_read_only_out(tmp_path, capsys):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        assert main(["table1", "--out", str(d), "--no-progress"]) == 2
        assert "cannot write" in capsys.readouterr().err
    finally:
        d.chmod(0o700)


def test_unwritable_out_is_reported(tmp_path, capsys, monkeypatch):
    import tempfile

    def refuse(*a, **k):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", refuse)  # what a read-only directory does for a non-root user
    assert main(["table1", "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    assert "cannot write there (Permission denied)" in capsys.readouterr().err


@pytest.mark.parametrize("args, what", [(["--seed", "-1"], "--seed"), (["--workers", "0"], "--workers"),
                                        (["--catalogue", "negatives", "--catalogue", "negatives"], "more than once")])
def test_other_sweep_arguments(tmp_path, capsys, args, what):
    assert main(["table1", "--out", str(tmp_path / "r"), "--no-progress", *args]) == 2
    assert what in capsys.readouterr().err


# ------------------------------------------------------------------------------ report, any catalogue
def _fake_records(scenarios, outcome="tn"):
    rows = []
    for s in scenarios:
        for i in range(2):
            rows.append({"scenario_id": s.id, "frame_index": i, "outcome": outcome, "success": outcome == "tp",
                         "fail_reason": "" if outcome in ("tp", "tn") else "missed", "t_detect_s": 0.01,
                         "t_render_s": 0.0, "t_noise_s": 0.0, "t_score_s": 0.0})
    return pd.DataFrame(rows)


@pytest.mark.parametrize("catalogue_text", [
    None,  # the negatives catalogue
    "scenarios: [{id: r1, table_row: 1, structure: {kind: flat}}, "  # a flat row, no paper values
    "{id: r2, table_row: 2, structure: {kind: stairs, stairs: {}}}, "
    "{id: r3, table_row: 3, structure: {kind: ramp, ramps: [{slope_deg: 4}]}}]\n",
])
def test_report_works_for_any_catalogue(tmp_path, catalogue_text):
    from benchmarks.report import write_report
    from benchmarks.sweep import SweepConfig

    scen = load_catalogue(catalogue_path("negatives") if catalogue_text is None else _cat(tmp_path, catalogue_text))
    cfg = SweepConfig(scenarios=scen, frames_scale=0.2)
    timing = {"wall_s": 1.0, "frames": 2 * len(scen), "workers": 1, "render_s": 0, "noise_s": 0, "detect_s": 0,
              "score_s": 0}
    files = write_report(tmp_path / "out", cfg, _fake_records(scen, "miss" if catalogue_text else "tn"), timing)
    md = files["markdown"].read_text()
    assert "## Time" in md and "## Trends" in md
    reasons = pd.read_csv(files["reasons_csv"], index_col=0)
    if catalogue_text:
        assert "| 1 | Flat (no ramp) |" in md and reasons.loc["r3", "missed"] == 2
    else:
        assert "neg_flat_obstacles" in md


def test_report_rejects_the_same_scenario_twice(tmp_path):
    from benchmarks.report import write_report
    from benchmarks.sweep import SweepConfig

    scen = load_catalogue(catalogue_path("negatives"))
    cfg = SweepConfig(scenarios=scen + scen)
    with pytest.raises(WheelsimError, match="more than once"):
        write_report(tmp_path / "o", cfg, _fake_records(scen + scen), {})
