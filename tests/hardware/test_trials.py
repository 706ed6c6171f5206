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
