"""Pin the trial-log schema: paper fact table, round trip, outcome rule, and error messages."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from invland_lib.hardware import trials as tr
from invland_lib.hardware.trials import (
    TrialLogError,
    load_trace,
    load_trials,
    outcome,
    paper_trials,
    write_trials,
)

HEADER = "trial_id,V_mps,phi_deg,pads_attached,body_contact"
GOOD_ROWS = ["t1,2.25,70,2,false", "t2,2.75,40,4,no", "t3,2.50,40,3,0"]


def _write(tmp_path: Path, lines: list[str], name: str = "log.csv") -> Path:
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return p


def _log(tmp_path: Path, rows: list[str], header: str = HEADER) -> Path:
    return _write(tmp_path, [header, *rows])


# --------------------------------------------------------------------------- paper table


def test_paper_table_has_the_three_fig6_trials() -> None:
    df = paper_trials()
    assert len(df) == 3
    assert list(df["outcome"]) == ["two_leg", "four_leg", "four_leg"]
    assert list(df["V_mps"]) == [2.25, 2.75, 2.50]
    assert list(df["phi_deg"]) == [70.0, 40.0, 40.0]
    assert list(df["pads_attached"]) == [2, 4, 4]
    assert not df["body_contact"].any()
    assert df["source"].str.contains("2209.11043").all()
    assert df["source"].str.contains("Fig. 6").all()


# --------------------------------------------------------------------------- outcome rule

OUTCOME_TABLE = [
    (0, False, "failure"),
    (1, False, "two_leg"),
    (2, False, "two_leg"),
    (3, False, "four_leg"),
    (4, False, "four_leg"),
    *[(p, True, "failure") for p in range(5)],
]


@pytest.mark.parametrize(("pads", "body", "expected"), OUTCOME_TABLE)
def test_outcome_rule(pads: int, body: bool, expected: str) -> None:
    assert outcome(pads, body) == expected


@pytest.mark.parametrize("pads", [-1, 5, 2.5, True])
def test_outcome_rejects_bad_pad_counts(pads: float) -> None:
    with pytest.raises(ValueError, match="pads_attached"):
        outcome(pads, False)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- good input


def test_load_good_log_types_and_outcome(tmp_path: Path) -> None:
    df = load_trials(_log(tmp_path, GOOD_ROWS))
    assert list(df["outcome"]) == ["two_leg", "four_leg", "four_leg"]
    assert df["pads_attached"].dtype == "int64"
    assert df["body_contact"].dtype == bool
    assert list(df["body_contact"]) == [False, False, False]
    # optional columns are always present so downstream code can rely on them
    for col in tr.OPTIONAL_COLUMNS:
        assert col in df.columns
    assert df["tau_trg_s"].isna().all()


@pytest.mark.parametrize(
    ("text", "value"), [("true", True), ("YES", True), ("1", True), ("False", False), ("no", False), ("0", False)]
)
def test_body_contact_spellings(tmp_path: Path, text: str, value: bool) -> None:
    df = load_trials(_log(tmp_path, [f"t1,2.0,60,4,{text}"]))
    assert bool(df["body_contact"].iloc[0]) is value


def test_round_trip(tmp_path: Path) -> None:
    df = paper_trials()
    df.loc[0, "tau_trg_s"] = 0.2345678901234
    df.loc[1, "my_nmm"] = 7.9
    out = write_trials(df, tmp_path / "sub" / "trials.csv")
    back = load_trials(out)
    pd.testing.assert_frame_equal(back, df)
    # no temp files left next to the target
    assert [p.name for p in out.parent.iterdir()] == ["trials.csv"]


def test_write_refuses_invalid_frame_and_keeps_old_file(tmp_path: Path) -> None:
    target = tmp_path / "trials.csv"
    write_trials(paper_trials(), target)
    before = target.read_text()
    bad = paper_trials()
    bad.loc[2, "phi_deg"] = 120.0
    with pytest.raises(ValueError, match=r"row 3 .*'phi_deg'"):
        write_trials(bad, target)
    assert target.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trials.csv"]


def test_stored_outcome_column_must_agree(tmp_path: Path) -> None:
    p = _log(tmp_path, ["t1,2.0,60,4,false,two_leg"], header=HEADER + ",outcome")
    with pytest.raises(ValueError, match=r"row 1 .*'outcome'"):
        load_trials(p)


# --------------------------------------------------------------------------- bad input


def test_missing_file() -> None:
    with pytest.raises(FileNotFoundError, match="no_such_log.csv"):
        load_trials("/nonexistent/dir/no_such_log.csv")


def test_missing_column(tmp_path: Path) -> None:
    p = _log(tmp_path, ["t1,2.0,60,4"], header="trial_id,V_mps,phi_deg,pads_attached")
    with pytest.raises(ValueError, match="body_contact"):
        load_trials(p)


def test_missing_column_suggests_close_name(tmp_path: Path) -> None:
    p = _log(tmp_path, ["t1,2.0,60,4,false"], header="trial_id,v_mps,phi_deg,pads_attached,body_contact")
    with pytest.raises(ValueError, match=r"'V_mps'.*found 'v_mps'"):
        load_trials(p)


@pytest.mark.parametrize(
    ("bad_row", "pattern"),
    [
        ("t2,2.5,120,4,false", r"row 2 \(line 3, trial_id 't2'\), column 'phi_deg'.*120"),
        ("t2,2.5,40,5,false", r"row 2 \(line 3, trial_id 't2'\), column 'pads_attached'"),
        ("t2,NaN,40,4,false", r"row 2 \(line 3, trial_id 't2'\), column 'V_mps'.*NaN"),
        ("t2,,40,4,false", r"row 2 .*column 'V_mps'.*missing"),
        ("t2,fast,40,4,false", r"row 2 .*column 'V_mps'.*not a number"),
        ("t2,-1,40,4,false", r"row 2 .*column 'V_mps'.*out of range"),
        ("t2,250,40,4,false", r"row 2 .*column 'V_mps'.*cm/s"),
        ("t2,9,40,4,false", r"row 2 .*column 'V_mps'.*km/h"),
        ("t2,2.5,40,2.5,false", r"row 2 .*column 'pads_attached'.*whole number"),
        ("t2,2.5,40,4,maybe", r"row 2 .*column 'body_contact'"),
        ("t1,2.5,40,4,false", r"row 2 \(line 3, trial_id 't1'\), column 'trial_id'.*duplicate.*row 1"),
    ],
)
def test_bad_cell_names_row_and_column(tmp_path: Path, bad_row: str, pattern: str) -> None:
    p = _log(tmp_path, ["t1,2.25,70,2,false", bad_row])
    with pytest.raises(ValueError, match=pattern):
        load_trials(p)


def test_optional_columns_are_range_checked(tmp_path: Path) -> None:
    p = _log(tmp_path, ["t1,2.0,60,4,false,240,7.9", "t2,2.0,60,4,false,0.24,12"], header=HEADER + ",tau_trg_s,my_nmm")
    with pytest.raises(TrialLogError) as info:
        load_trials(p)
    msg = str(info.value)
    assert "row 1" in msg and "'tau_trg_s'" in msg and "milliseconds" in msg
    assert "row 2" in msg and "'my_nmm'" in msg


def test_radians_looking_phi(tmp_path: Path) -> None:
    p = _log(tmp_path, ["t1,2.25,1.22,2,false", "t2,2.75,0.70,4,false"])
    with pytest.raises(ValueError, match=r"'phi_deg', row 1 \(trial_id 't1'\), row 2 .*radians"):
        load_trials(p)
    # escape hatch for a genuine (if implausible) log
    assert len(load_trials(p, check_units=False)) == 2


def test_all_errors_reported_together(tmp_path: Path) -> None:
    p = _log(tmp_path, ["t1,2.25,120,2,false", "t2,2.75,40,7,false", "t3,x,40,4,false"])
    with pytest.raises(TrialLogError) as info:
        load_trials(p)
    assert len(info.value.problems) == 3
    msg = str(info.value)
    for frag in ("row 1", "'phi_deg'", "row 2", "'pads_attached'", "row 3", "'V_mps'"):
        assert frag in msg


def test_error_list_is_capped(tmp_path: Path) -> None:
    rows = [f"t{i},99,40,4,false" for i in range(30)]
    with pytest.raises(TrialLogError) as info:
        load_trials(_log(tmp_path, rows))
    assert len(info.value.problems) == 30
    assert "and 10 more" in str(info.value)


def test_blank_lines_keep_file_line_numbers(tmp_path: Path) -> None:
    p = _write(tmp_path, [HEADER, "t1,2.25,70,2,false", "", "t2,2.5,120,4,false"])
    with pytest.raises(ValueError, match=r"row 2 \(line 4, trial_id 't2'\), column 'phi_deg'"):
        load_trials(p)


# --------------------------------------------------------------------------- trace

TRACE_HEADER = "trial_id,t_s,tau_s,theta_x_per_s,d_ceil_m"


def _trace_rows(tid: str, n: int = 5, dt: float = 0.01) -> list[str]:
    return [f"{tid},{i * dt:.3f},{0.4 - 0.05 * i:.3f},{-2.0 - i:.1f},{0.8 - 0.1 * i:.2f}" for i in range(n)]


def test_trace_loads(tmp_path: Path) -> None:
    trials = load_trials(_log(tmp_path, GOOD_ROWS))
    p = _write(tmp_path, [TRACE_HEADER, *_trace_rows("t1"), *_trace_rows("t2")], "trace.csv")
    df = load_trace(p, trials)
    assert list(df.columns) == list(tr.TRACE_COLUMNS)
    assert len(df) == 10
    assert df["t_s"].dtype == "float64"


def test_trace_non_monotonic_time(tmp_path: Path) -> None:
    rows = _trace_rows("t1")
    rows[3] = "t1,0.015,0.25,-5.0,0.5"  # goes back in time after 0.020 at row 3
    p = _write(tmp_path, [TRACE_HEADER, *rows], "trace.csv")
    with pytest.raises(ValueError, match=r"row 4 \(line 5, trial_id 't1'\), column 't_s'.*row 3"):
        load_trace(p)


def test_trace_unknown_trial(tmp_path: Path) -> None:
    trials = load_trials(_log(tmp_path, GOOD_ROWS))
    p = _write(tmp_path, [TRACE_HEADER, *_trace_rows("t1"), *_trace_rows("zz")], "trace.csv")
    with pytest.raises(ValueError, match=r"row 6, column 'trial_id'.*'zz'"):
        load_trace(p, trials)


def test_trace_missing_column_and_file(tmp_path: Path) -> None:
    p = _write(tmp_path, ["trial_id,t_s,tau_s", "t1,0,0.3"], "trace.csv")
    with pytest.raises(ValueError, match="theta_x_per_s"):
        load_trace(p)
    with pytest.raises(FileNotFoundError, match="missing_trace.csv"):
        load_trace(tmp_path / "missing_trace.csv")


def test_trace_bad_cells(tmp_path: Path) -> None:
    rows = _trace_rows("t1")
    rows[1] = "t1,0.01,nan,-3.0,800"
    p = _write(tmp_path, [TRACE_HEADER, *rows], "trace.csv")
    with pytest.raises(TrialLogError) as info:
        load_trace(p)
    msg = str(info.value)
    assert "row 2" in msg and "'tau_s'" in msg
    assert "'d_ceil_m'" in msg and "mm or cm" in msg


def test_trace_in_milliseconds(tmp_path: Path) -> None:
    rows = [f"t1,{i * 10},{0.4 - 0.05 * i:.3f},-2.0,{0.8 - 0.1 * i:.2f}" for i in range(5)]
    p = _write(tmp_path, [TRACE_HEADER, *rows], "trace.csv")
    with pytest.raises(ValueError, match=r"'t_s'.*milliseconds"):
        load_trace(p)


def test_trace_off_rate_warns(tmp_path: Path) -> None:
    p = _write(tmp_path, [TRACE_HEADER, *_trace_rows("t1", dt=0.1)], "trace.csv")
    with pytest.warns(UserWarning, match="Hz"):
        df = load_trace(p)
    assert math.isclose(df["t_s"].iloc[-1], 0.4)


# --------------------------------------------------------------------------- the row models and their messages


def test_row_model_holds_the_column_rules() -> None:
    row = tr.TrialRow.model_validate(
        {"trial_id": "a", "V_mps": "2.5", "phi_deg": "40", "pads_attached": "3", "body_contact": "YES"}
    )
    assert (row.V_mps, row.phi_deg, row.pads_attached, row.body_contact) == (2.5, 40.0, 3, True)
    assert math.isnan(row.tau_trg_s) and math.isnan(row.my_nmm)
    assert tr.REQUIRED_COLUMNS == ("trial_id", "V_mps", "phi_deg", "pads_attached", "body_contact")
    assert tr.OPTIONAL_COLUMNS == ("tau_trg_s", "my_nmm", "source", "notes")
    assert tr.TRACE_COLUMNS == ("trial_id", "t_s", "tau_s", "theta_x_per_s", "d_ceil_m")


@pytest.mark.parametrize(
    ("bad_row", "message"),
    [
        # unit mix-ups of the speed, each mapped back to the 2.5 m/s it probably was
        ("t2,250,40,4,false", "250 out of range (must be > 0 and <= 6); looks like cm/s (= 2.5 m/s?)"),
        ("t2,2500,40,4,false", "2500 out of range (must be > 0 and <= 6); looks like mm/s (= 2.5 m/s?)"),
        ("t2,9,40,4,false", "9 out of range (must be > 0 and <= 6); looks like km/h (= 2.5 m/s?)"),
        ("t2,0,40,4,false", "0 out of range (must be > 0 and <= 6)"),
        ("t2,inf,40,4,false", "'inf' is not finite"),
        ("t2,2.5,120,4,false", "120 out of range (must be >= 0 and <= 90); phi is measured from the horizontal"),
        ("t2,2.5,-10,4,false", "-10 out of range (must be >= 0 and <= 90); phi is measured upward"),
        ("t2,2.5,40,5,false", "5 out of range (must be >= 0 and <= 4); the robot has 4 legs"),
        ("t2,2.5,40,2.5,false", "'2.5' is not a whole number"),
        ("t2,2.5,40,4,", "missing value (column is required)"),
    ],
)
def test_cell_message_with_numbers(tmp_path: Path, bad_row: str, message: str) -> None:
    with pytest.raises(TrialLogError) as info:
        load_trials(_log(tmp_path, ["t1,2.25,70,2,false", bad_row]))
    (problem,) = info.value.problems
    assert problem.startswith("row 2 (line 3, trial_id 't2'), column ")
    assert message in problem


def test_180_minus_phi_hint_gives_the_angle(tmp_path: Path) -> None:
    with pytest.raises(TrialLogError, match=r"use 180 - phi = 60$"):
        load_trials(_log(tmp_path, ["t1,2.5,120,4,false"]))


@pytest.mark.parametrize("text", ["on", "off", "t", "f", "y", "n", "2", "-1", "truee"])
def test_body_contact_only_documented_spellings(tmp_path: Path, text: str) -> None:
    # pydantic's lax bool would take on/off, t/f and y/n; the schema documents true/false, 1/0, yes/no
    with pytest.raises(TrialLogError) as info:
        load_trials(_log(tmp_path, [f"t1,2.0,60,4,{text}"]))
    assert info.value.problems == [
        f"row 1 (line 2, trial_id 't1'), column 'body_contact': {text!r} is not a boolean; "
        "use true/false, 1/0 or yes/no"
    ]


def test_single_radian_phi_is_flagged(tmp_path: Path) -> None:
    # 1.2 rad = 68.8 deg: a lone value at or below pi/2 = 1.5708 is already suspicious
    with pytest.raises(TrialLogError, match=r"'phi_deg', row 1 \(trial_id 't1'\): every value is <= pi/2 \(max 1.2\)"):
        load_trials(_log(tmp_path, ["t1,2.25,1.2,2,false"]))
    # one value above pi/2 (here 1.6) clears the column
    assert list(load_trials(_log(tmp_path, ["t1,2.25,1.2,2,false", "t2,2.25,1.6,2,false"]))["phi_deg"]) == [1.2, 1.6]


def test_moment_in_newton_metres_is_flagged(tmp_path: Path) -> None:
    p = _log(tmp_path, ["t1,2.0,60,4,false,0.008", "t2,2.0,60,4,false,"], header=HEADER + ",my_nmm")
    with pytest.raises(
        TrialLogError, match=r"'my_nmm', row 1 \(trial_id 't1'\): every value is <= 0.01 -- looks like N m"
    ):
        load_trials(p)
    assert load_trials(p, check_units=False)["my_nmm"].iloc[0] == 0.008


def test_optional_numbers_blank_nan_and_inf(tmp_path: Path) -> None:
    p = _log(tmp_path, ["t1,2.0,60,4,false,,NaN", "t2,2.0,60,4,false,0.25,8"], header=HEADER + ",tau_trg_s,my_nmm")
    df = load_trials(p)
    assert df["tau_trg_s"].isna().tolist() == [True, False] and df["my_nmm"].isna().tolist() == [True, False]
    assert (df["tau_trg_s"].iloc[1], df["my_nmm"].iloc[1]) == (0.25, 8.0)
    bad = _log(tmp_path, ["t1,2.0,60,4,false,-inf,"], header=HEADER + ",tau_trg_s,my_nmm")
    with pytest.raises(TrialLogError, match=r"row 1 .*column 'tau_trg_s': '-inf' is not finite"):
        load_trials(bad)


def test_extra_columns_kept_as_text_and_outcome_recomputed(tmp_path: Path) -> None:
    p = _log(tmp_path, ["t1,2.0,60,4,false, 007 ,four_leg", "t2,2.0,60,1,true,,"], header=HEADER + ",pilot,outcome")
    df = load_trials(p)
    assert list(df.columns) == [*tr.REQUIRED_COLUMNS, *tr.OPTIONAL_COLUMNS, "pilot", "outcome"]
    assert list(df["pilot"]) == ["007", ""] and df["pilot"].dtype == "str"
    assert list(df["outcome"]) == ["four_leg", "failure"]  # the empty stored outcome is filled in


def test_comment_lines_keep_line_numbers(tmp_path: Path) -> None:
    p = _write(tmp_path, ["# flown 2024-05-01", "# second comment", HEADER, "t1,2.25,70,2,false", "t2,2.5,40,9,false"])
    with pytest.raises(TrialLogError, match=r"^.*\n  - row 2 \(line 5, trial_id 't2'\), column 'pads_attached'"):
        load_trials(p)


def test_row_numbers_count_malformed_records(tmp_path: Path) -> None:
    p = _log(tmp_path, ["t1,2.0,60,4,false,extra", "t2,2.0", "t3,2.0,60,4,x"])
    with pytest.raises(TrialLogError) as info:
        load_trials(p)
    assert info.value.problems == [
        "row 1 (line 2): expected 5 fields, got 6 (unquoted comma in a text field?)",
        "row 2 (line 3): expected 5 fields, got 2 (unquoted comma in a text field?)",
        "row 3 (line 4, trial_id 't3'), column 'body_contact': 'x' is not a boolean; use true/false, 1/0 or yes/no",
    ]


def test_trace_cell_messages_with_numbers(tmp_path: Path) -> None:
    rows = _trace_rows("t1")
    rows[1] = "t1,0.01,-1,inf,-0.06"
    rows[2] = "t1,0.02,12,-3.0,25"
    with pytest.raises(TrialLogError) as info:
        load_trace(_write(tmp_path, [TRACE_HEADER, *rows], "trace.csv"))
    assert info.value.problems == [
        "row 2 (line 3, trial_id 't1'), column 'tau_s': -1 out of range (must be >= 0 and <= 10); "
        "clamp tau to [0, 10] s as the emulated sensor does",
        "row 2 (line 3, trial_id 't1'), column 'theta_x_per_s': 'inf' is not finite",
        "row 2 (line 3, trial_id 't1'), column 'd_ceil_m': -0.06 out of range (must be >= -0.05 and <= 10)",
        "row 3 (line 4, trial_id 't1'), column 'tau_s': 12 out of range (must be >= 0 and <= 10); "
        "looks like milliseconds",
        "row 3 (line 4, trial_id 't1'), column 'd_ceil_m': 25 out of range (must be >= -0.05 and <= 10); "
        "looks like mm or cm",
    ]


def test_trace_interleaved_trials_and_unknown_count(tmp_path: Path) -> None:
    rows = [r for pair in zip(_trace_rows("t1"), _trace_rows("t2")) for r in pair]
    df = load_trace(_write(tmp_path, [TRACE_HEADER, *rows], "trace.csv"), ["t1", "t2"])
    assert list(df["trial_id"][:4]) == ["t1", "t2", "t1", "t2"] and df["t_s"].iloc[-1] == 0.04
    with pytest.raises(TrialLogError) as info:
        load_trace(_write(tmp_path, [TRACE_HEADER, *rows], "trace.csv"), ["t1"])
    assert info.value.problems == [
        "row 2, column 'trial_id': trial_id 't2' is not in the trial table (5 row(s), first at row 2)"
    ]
