"""Real-flight trial logs: schema, validation, loading and atomic writing.

A *trial* is one real inverted-landing attempt: the robot is flown at a commanded speed and
flight angle toward the ceiling, the policy decides when to flip, and afterwards someone
records how many leg pads stuck and whether the body (or a propeller) hit the ceiling. These
records are what the paper plots as markers in Fig. 4b and what its Fig. 6 examples are.

Trial table (one CSV row per trial)
-----------------------------------

=================  ========  ========  ==============================================
column             required  unit      rule
=================  ========  ========  ==============================================
``trial_id``       yes       --        non-empty text, unique within the file
``V_mps``          yes       m/s       approach speed, ``0 < V_mps <= 6``
``phi_deg``        yes       degree    flight angle from the horizontal, ``0..90``
                                       (90 = straight up)
``pads_attached``  yes       count     integer ``0..4``: leg pads stuck to the ceiling
``body_contact``   yes       --        ``true/false``, ``1/0`` or ``yes/no``
                                       (any case): body or propeller hit the ceiling
``tau_trg_s``      no        s         time-to-contact at the flip trigger, ``0..10``
``my_nmm``         no        N mm      commanded flip moment My, ``0..10``
``source``         no        --        free text (who/where the numbers come from)
``notes``          no        --        free text
=================  ========  ========  ==============================================

The column rules are the fields of :class:`TrialRow` (and :class:`TraceRow` below), pydantic models
that validate each CSV row. Empty cells are allowed only in optional columns (an optional
number may also read ``nan``). Unknown extra columns are kept as text.
Lines before the header that start with ``#`` are comments; :func:`write_trials` puts the
file's provenance record there, as one line ``# invland_provenance: {...json...}``
(:func:`read_trials_provenance` reads it back).
An ``outcome`` column in the file is optional; if present it must agree with
:func:`outcome`, and it is always recomputed on load (it is derived, so
:func:`write_trials` does not store it).

Outcome rule (:func:`outcome`), matching the marker classes of the paper's Fig. 4b:

====================  ==============  ============
pads_attached         body_contact    outcome
====================  ==============  ============
3 or 4                false           ``four_leg``
1 or 2                false           ``two_leg``
0                     any             ``failure``
any                   true            ``failure``
====================  ==============  ============

Three stuck pads count as a four-leg landing because the body is then held by both the fore
and the hind legs -- the swing-up the paper is after has happened.

Observation trace (optional second CSV, long format, ~100 Hz like the mocap stream)
---------------------------------------------------------------------------------

=================  ======  =====================================================
column             unit    rule
=================  ======  =====================================================
``trial_id``       --      must exist in the trial table when one is given
``t_s``            s       finite; strictly increasing within each trial
``tau_s``          s       time to contact D_ceil / Vz, finite, ``0..10``
                           (the emulated sensor clamps to this range)
``theta_x_per_s``  1/s     optical-flow cue Vx / D_ceil, finite, either sign
``d_ceil_m``       m       distance sensor-to-ceiling, finite, ``-0.05..10``
                           (small negatives tolerated for mocap noise)
=================  ======  =====================================================

Errors
------
All problems in a file are collected and reported together (up to ``MAX_REPORTED``) in
one :class:`TrialLogError` (a ``ValueError``). Each per-cell message names the 1-based data
row (the first record after the header is row 1), the file line, the ``trial_id`` and the
column, and -- where a value looks like a unit mix-up (radians, cm/s, km/h, ms) -- says so.
A missing file raises ``FileNotFoundError`` with the path.
"""

from __future__ import annotations

import csv
import difflib
import errno
import functools
import io
import json
import math
import os
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pandas as pd
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, ValidationInfo, field_validator

from invland_lib.facts import paper_trials_path
from invland_lib.provenance import provenance, write_text_atomic

__all__ = [
    "REQUIRED_COLUMNS",
    "OPTIONAL_COLUMNS",
    "TRACE_COLUMNS",
    "OUTCOMES",
    "MAX_REPORTED",
    "TrialLogError",
    "TrialRow",
    "TraceRow",
    "outcome",
    "load_trials",
    "load_trace",
    "paper_trials",
    "read_trials_provenance",
    "write_trials",
]

OUTCOMES: tuple[str, ...] = ("four_leg", "two_leg", "failure")
MAX_REPORTED = 20

# Limits. V: the real robot could only be tested in a sub-region of the trained 1.5-3.5 m/s
# because of its acceleration limits, so 6 m/s is a generous physical ceiling.
V_MAX_MPS = 6.0
PHI_RANGE_DEG = (0.0, 90.0)
PADS_RANGE = (0, 4)
TAU_RANGE_S = (0.0, 10.0)  # same clamp as the emulated tau sensor
MY_RANGE_NMM = (0.0, 10.0)  # one rotor pair at full thrust gives about 9.6 N mm
D_CEIL_RANGE_M = (-0.05, 10.0)
TRACE_RATE_HZ = 100.0

PROVENANCE_PREFIX = "# invland_provenance: "


def outcome(pads_attached: int, body_contact: bool) -> str:
    """Classify one landing as ``"four_leg"``, ``"two_leg"`` or ``"failure"``.

    3-4 pads without body contact -> four_leg; 1-2 pads without body contact -> two_leg;
    no pads, or any body/propeller contact -> failure (see the module docstring).
    """
    if isinstance(pads_attached, (bool, np.bool_)):
        raise ValueError(f"pads_attached must be an integer 0..4, got {pads_attached!r}")
    pads = int(pads_attached)
    if pads != pads_attached or not PADS_RANGE[0] <= pads <= PADS_RANGE[1]:
        raise ValueError(f"pads_attached must be an integer 0..4, got {pads_attached!r}")
    if not isinstance(body_contact, (bool, np.bool_)):
        raise ValueError(f"body_contact must be a bool, got {body_contact!r}")
    if body_contact or pads == 0:
        return "failure"
    return "four_leg" if pads >= 3 else "two_leg"


# --------------------------------------------------------------------------------------
# the column rules: one pydantic model per CSV row
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Hint:
    """Field metadata: what an out-of-range value of the column probably is (a unit mix-up), or ``""``."""

    say: str | Callable[[float], str]

    def __call__(self, value: float) -> str:
        return self.say(value) if callable(self.say) else self.say


def _speed_hint(v: float) -> str:
    # Typical real trials are 1.5-3.5 m/s; map the value back through common wrong units.
    if 100 <= v <= 600:
        return f"looks like cm/s (= {v / 100:g} m/s?)"
    if 1000 <= v <= 6000:
        return f"looks like mm/s (= {v / 1000:g} m/s?)"
    if V_MAX_MPS < v <= 25:
        return f"looks like km/h (= {v / 3.6:.3g} m/s?)"
    return ""


def _phi_hint(phi: float) -> str:
    if 90 < phi <= 180:
        return (
            "phi is measured from the horizontal with 90 = straight up; approaching from the other side? "
            f"use 180 - phi = {180 - phi:g}"
        )
    if phi < 0:
        return "phi is measured upward from the horizontal; the robot must climb toward the ceiling"
    return ""


def _ms_hint(tau: float) -> str:
    return "looks like milliseconds" if tau > TAU_RANGE_S[1] else ""


def _tau_hint(tau: float) -> str:
    return _ms_hint(tau) or f"clamp tau to [{TAU_RANGE_S[0]:g}, {TAU_RANGE_S[1]:g}] s as the emulated sensor does"


_MY_HINT = "My is in N mm (0..8 commanded; about 9.6 N mm is the physical maximum)"


_SPELLED_BOOL = {"true": True, "1": True, "yes": True, "false": False, "0": False, "no": False}


def _csv_bool(raw: Any) -> Any:
    # Exactly the documented spellings: pydantic's own lax bool would also take on/off, t/f, y/n.
    if str(raw).lower() not in _SPELLED_BOOL:
        raise ValueError(f"{raw!r} is not a boolean; use true/false, 1/0 or yes/no")
    return _SPELLED_BOOL[str(raw).lower()]


def _finite(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False) -> Any:
    """Field constraints of a finite number within [lo, hi] (or (lo, hi] when ``lo_open``)."""
    return Field(gt=lo if lo_open else None, ge=None if lo_open else lo, le=hi, allow_inf_nan=False)


class TrialRow(BaseModel):
    """One row of the trial table (columns, units and ranges as in the module docstring).

    Cells arrive as stripped text and an empty cell as an absent key, so that a required column
    reports "missing" and an optional one takes its default. ``outcome`` is read only to be checked
    against :func:`outcome`; the loaded table always recomputes it.
    """

    model_config = ConfigDict(extra="ignore")

    trial_id: str
    V_mps: Annotated[float, _finite(0.0, V_MAX_MPS, lo_open=True), Hint(_speed_hint)]
    phi_deg: Annotated[float, _finite(*PHI_RANGE_DEG), Hint(_phi_hint)]
    pads_attached: Annotated[int, Field(ge=PADS_RANGE[0], le=PADS_RANGE[1]), Hint("the robot has 4 legs")]
    body_contact: Annotated[bool, BeforeValidator(_csv_bool)]
    tau_trg_s: Annotated[float, _finite(*TAU_RANGE_S), Hint(_ms_hint)] = math.nan
    my_nmm: Annotated[float, _finite(*MY_RANGE_NMM), Hint(_MY_HINT)] = math.nan
    source: str = ""
    notes: str = ""
    outcome: str = ""

    @field_validator("outcome")
    @classmethod
    def _agrees_with_rule(cls, given: str, info: ValidationInfo) -> str:
        pads, body = info.data.get("pads_attached"), info.data.get("body_contact")
        if pads is not None and body is not None and given != (expect := outcome(pads, body)):
            raise ValueError(
                f"{given!r} disagrees with pads_attached={pads}, body_contact={str(body).lower()} "
                f"(rule gives {expect!r})"
            )
        return given


class TraceRow(BaseModel):
    """One sample of the observation trace (module docstring); extra columns are ignored."""

    model_config = ConfigDict(extra="ignore")

    trial_id: str
    t_s: Annotated[float, _finite()]
    tau_s: Annotated[float, _finite(*TAU_RANGE_S), Hint(_tau_hint)]
    theta_x_per_s: Annotated[float, _finite()]
    d_ceil_m: Annotated[
        float, _finite(*D_CEIL_RANGE_M), Hint(lambda d: "looks like mm or cm" if d > D_CEIL_RANGE_M[1] else "")
    ]


REQUIRED_COLUMNS: tuple[str, ...] = tuple(c for c, f in TrialRow.model_fields.items() if f.is_required())
OPTIONAL_COLUMNS: tuple[str, ...] = tuple(
    c for c, f in TrialRow.model_fields.items() if not f.is_required() and c != "outcome"
)
TRACE_COLUMNS: tuple[str, ...] = tuple(TraceRow.model_fields)

_DTYPES = {float: "float64", int: "int64", bool: "bool", str: "str"}
_BOUND_OPS = (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))
# pydantic's error types in plain words (the out-of-range ones are worded with the bounds and a hint)
_WORDS = {
    "missing": "missing value (column is required)",
    "finite_number": "{raw!r} is not finite",
    "float_parsing": "{raw!r} is not a number",
    "int_parsing": "{raw!r} is not a whole number",
}


# --------------------------------------------------------------------------------------
# errors: every problem of a file, each naming row, line, trial_id and column
# --------------------------------------------------------------------------------------


class TrialLogError(ValueError):
    """A trial log or trace failed validation; ``problems`` lists every message found."""

    def __init__(self, where: str, problems: list[str]) -> None:
        self.where = where
        self.problems = list(problems)
        shown = self.problems[:MAX_REPORTED]
        lines = [f"{where}: {len(self.problems)} problem(s):"] + [f"  - {p}" for p in shown]
        if len(self.problems) > len(shown):
            lines.append(f"  ... and {len(self.problems) - len(shown)} more")
        super().__init__("\n".join(lines))


def _raise_if_any(where: str, problems: list[str]) -> None:
    if problems:
        raise TrialLogError(where, problems)


@dataclass(frozen=True)
class _Record:
    row: int  # 1-based data row (first record after the header is 1)
    line: int  # 1-based physical line in the file where the record ends
    cells: dict[str, str]  # stripped

    def label(self, column: str | None = None) -> str:
        tid = self.cells.get("trial_id", "")
        s = f"row {self.row} (line {self.line}"
        s += f", trial_id {tid!r})" if tid else ")"
        return s + (f", column {column!r}" if column else "")


def _cell_message(model: type[BaseModel], err: dict[str, Any]) -> str:
    """Plain words for one of pydantic's per-field errors, with the field's unit hint when out of range."""
    kind, raw = err["type"], err.get("input")
    if kind == "value_error":
        return str(err["ctx"]["error"])
    if kind == "finite_number" and str(raw).lower() == "nan":
        return "NaN in a required column"
    if kind in _WORDS:
        return _WORDS[kind].format(raw=raw)
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        meta = model.model_fields[err["loc"][0]].metadata
        bounds = " and ".join(f"{op} {getattr(m, k):g}" for m in meta for k, op in _BOUND_OPS if hasattr(m, k))
        hint = next((m(float(raw)) for m in meta if isinstance(m, Hint)), "")
        return f"{float(raw):g} out of range (must be {bounds}){hint and '; ' + hint}"
    return err["msg"]


@functools.cache
def _optional_numbers(model: type[BaseModel]) -> frozenset[str]:
    # An optional number may read "nan" as well as nothing: both load as NaN.
    return frozenset(c for c, f in model.model_fields.items() if f.annotation is float and not f.is_required())


def _validated(model: type[BaseModel], rec: _Record, problems: list[str]) -> Any:
    """``rec`` as a ``model``, or None after adding one problem per bad cell."""
    blank = _optional_numbers(model)
    cells = {c: v for c, v in rec.cells.items() if v and not (c in blank and v.lower() == "nan")}
    try:
        return model.model_validate(cells)
    except ValidationError as err:
        for e in err.errors(include_url=False):
            problems.append(f"{rec.label(str(e['loc'][0]))}: {_cell_message(model, e)}")
        return None


def _frame(model: type[BaseModel], rows: list[Any], records: list[_Record], text_columns: list[str]) -> pd.DataFrame:
    """The validated rows as columns of the fields' dtypes, then ``text_columns`` from the cells, as text."""
    fields = [(c, f) for c, f in model.model_fields.items() if c != "outcome"]
    data = {c: pd.Series([getattr(r, c) for r in rows], dtype=_DTYPES[f.annotation]) for c, f in fields}
    data.update({c: pd.Series([rec.cells.get(c, "") for rec in records], dtype="str") for c in text_columns})
    return pd.DataFrame(data)


# --------------------------------------------------------------------------------------
# CSV reading (csv module rather than pandas so that every record keeps its line number)
# --------------------------------------------------------------------------------------


def _open_text(path: str | os.PathLike[str], what: str) -> str:
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(errno.ENOENT, f"{what} not found", str(p))
    try:
        return p.read_text(encoding="utf-8-sig")  # -sig: spreadsheets often add a BOM
    except UnicodeDecodeError as exc:
        raise TrialLogError(str(p), [f"file is not UTF-8 text ({exc})"]) from None


def _strip_comments(text: str) -> tuple[list[str], str]:
    """Split off the ``#`` lines before the header: (those lines, text with them blanked).

    Blank lines keep every later record on its own line number in error messages.
    """
    lines = text.split("\n")
    comments = []
    for i, line in enumerate(lines):
        if line.startswith("#"):
            comments.append(line)
            lines[i] = ""
        elif line.strip():
            break
    return comments, "\n".join(lines)


def _read_records(text: str, where: str, required: Iterable[str]) -> tuple[list[str], list[_Record], list[str]]:
    """(header, records, problems) of a CSV text; raises at once when a required column is missing."""
    _, text = _strip_comments(text)
    reader = csv.reader(io.StringIO(text, newline=""))
    header: list[str] | None = None
    records: list[_Record] = []
    problems: list[str] = []
    row_no = 0
    try:
        for raw in reader:
            if not raw or all(not c.strip() for c in raw):
                continue  # blank lines carry no data; line numbers still stay right
            if header is None:
                header = [c.strip() for c in raw]
                dupes = sorted({c for c in header if header.count(c) > 1})
                if dupes:
                    problems.append(f"header: duplicate column name(s) {dupes}")
                if any(not c for c in header):
                    problems.append("header: empty column name")
                continue
            row_no += 1
            if len(raw) != len(header):
                problems.append(
                    f"row {row_no} (line {reader.line_num}): expected {len(header)} fields, "
                    f"got {len(raw)} (unquoted comma in a text field?)"
                )
                continue
            records.append(_Record(row_no, reader.line_num, {h: c.strip() for h, c in zip(header, raw)}))
    except csv.Error as exc:
        problems.append(f"line {reader.line_num}: malformed CSV ({exc})")
    if header is None:
        problems.append("file is empty (no header line)")
        header = []
    missing = [c for c in required if c not in header]
    if missing:
        hints = []
        for c in missing:
            close = difflib.get_close_matches(c, header, n=1, cutoff=0.6)
            close += [h for h in header if h.lower() == c.lower() and h not in close]
            if close:
                hints.append(f"{c!r} (found {close[0]!r} -- names are case-sensitive and carry the unit)")
        msg = f"missing required column(s): {', '.join(repr(c) for c in missing)}"
        problems.append(msg + ("; did you mean: " + "; ".join(hints) if hints else ""))
        raise TrialLogError(where, problems)  # per-cell checks are meaningless without the columns
    return header, records, problems


# --------------------------------------------------------------------------------------
# trial table
# --------------------------------------------------------------------------------------


def _parse_trials(text: str, where: str, check_units: bool) -> pd.DataFrame:
    header, records, problems = _read_records(text, where, REQUIRED_COLUMNS)
    seen: dict[str, int] = {}
    rows = []
    for rec in records:
        tid = rec.cells["trial_id"]
        if tid in seen:
            problems.append(f"{rec.label('trial_id')}: duplicate trial_id {tid!r} (first used in row {seen[tid]})")
        elif tid:
            seen[tid] = rec.row
        rows.append(_validated(TrialRow, rec, problems))
    # File-level unit heuristics: only meaningful once the cells themselves parsed.
    if check_units and records and not problems:
        phis = np.array([r.phi_deg for r in rows])
        if np.all(phis <= math.pi / 2 + 1e-9):
            problems.append(
                f"column 'phi_deg', {_row_list(records)}: every value is <= pi/2 (max {phis.max():g}) -- looks "
                "like radians; convert with numpy.degrees (or pass check_units=False if real)"
            )
        given = [(rec, r.my_nmm) for rec, r in zip(records, rows) if math.isfinite(r.my_nmm)]
        if given and all(0 < m <= 0.0101 for _, m in given):
            problems.append(
                f"column 'my_nmm', {_row_list([rec for rec, _ in given])}: every value is <= 0.01 -- looks like "
                "N m; multiply by 1000 for N mm (or pass check_units=False if real)"
            )
    _raise_if_any(where, problems)
    extras = [c for c in header if c not in TrialRow.model_fields]
    df = _frame(TrialRow, rows, records, extras)
    df["outcome"] = pd.Series([outcome(r.pads_attached, r.body_contact) for r in rows], dtype="str")
    return df


def _row_list(records: list[_Record]) -> str:
    # Same "row N (trial_id ...)" wording as per-cell messages, so one grep finds both.
    shown = [f"row {r.row} (trial_id {r.cells['trial_id']!r})" for r in records[:10]]
    return ", ".join(shown) + (f", ... ({len(records)} rows)" if len(records) > 10 else "")


def load_trials(path: str | os.PathLike[str], *, check_units: bool = True) -> pd.DataFrame:
    """Load and validate a trial-log CSV (schema in the module docstring).

    Returns one row per trial with columns ``trial_id, V_mps, phi_deg, pads_attached,
    body_contact, tau_trg_s, my_nmm, source, notes`` (absent optional columns are filled
    with NaN / empty text), then any extra columns of the file, then ``outcome``.

    ``check_units=False`` turns off the whole-file heuristics (e.g. "all phi <= pi/2 looks
    like radians") for the rare log where such values are genuine. Per-cell range checks
    always apply.

    Raises FileNotFoundError for a missing file and TrialLogError (a ValueError) listing
    every problem found.
    """
    text = _open_text(path, "trial log")
    return _parse_trials(text, str(path), check_units)


def paper_trials() -> pd.DataFrame:
    """The three real-flight trials named in the paper's Fig. 6 caption, as a validated table."""
    return load_trials(paper_trials_path())


def _to_csv_text(df: pd.DataFrame) -> str:
    missing = [c for c in REQUIRED_COLUMNS if c not in df.columns]
    if missing:
        raise TrialLogError("DataFrame to write", [f"missing required column(s): {', '.join(map(repr, missing))}"])
    # outcome is derived; storing it would only invite disagreement with the pad counts.
    frame = df.drop(columns=[c for c in ("outcome",) if c in df.columns]).copy()
    if pd.api.types.is_bool_dtype(frame["body_contact"]):
        frame["body_contact"] = frame["body_contact"].map({True: "true", False: "false"})
    # Stable column order: schema columns first, extras after.
    order = [c for c in REQUIRED_COLUMNS + OPTIONAL_COLUMNS if c in frame.columns]
    order += [c for c in frame.columns if c not in order]
    buf = io.StringIO()
    frame[order].to_csv(buf, index=False, lineterminator="\n")  # floats as repr: lossless
    return buf.getvalue()


def read_trials_provenance(path: str | os.PathLike[str]) -> dict | None:
    """The provenance record in a trial log's comment header (None when it has none).

    Raises TrialLogError when the header is there but is not a JSON object.
    """
    comments, _ = _strip_comments(_open_text(path, "trial log"))
    for line in comments:
        if line.startswith(PROVENANCE_PREFIX):
            try:
                record = json.loads(line[len(PROVENANCE_PREFIX) :])
            except ValueError as err:
                raise TrialLogError(str(path), [f"provenance header is not valid JSON ({err})"]) from None
            if not isinstance(record, dict):
                raise TrialLogError(str(path), ["provenance header is not a JSON object"])
            return record
    return None


def write_trials(
    df: pd.DataFrame,
    path: str | os.PathLike[str],
    *,
    check_units: bool = True,
    prov: dict | None = None,
) -> Path:
    """Validate ``df`` and write it as a trial-log CSV, atomically, with its provenance.

    ``prov`` (default: a bare :func:`invland_lib.provenance.provenance` record of kind
    ``trial_log``) goes in a one-line comment header (see :func:`read_trials_provenance`).
    The exact text that will land on disk is parsed with the same validator as
    :func:`load_trials` first, so a written file always loads back. The file is written to
    a temporary sibling and moved into place with ``os.replace``, so readers never see a
    half-written log and a failed validation leaves any existing file untouched.
    """
    target = Path(path)
    record = prov if prov is not None else provenance(kind="trial_log", rows=len(df))
    header = PROVENANCE_PREFIX + json.dumps(record, sort_keys=True, default=str).replace("\n", " ") + "\n"
    text = header + _to_csv_text(df)
    _parse_trials(text, f"DataFrame to write to {target}", check_units)
    write_text_atomic(target, text)
    return target


# --------------------------------------------------------------------------------------
# observation trace
# --------------------------------------------------------------------------------------


def load_trace(
    path: str | os.PathLike[str],
    trials: pd.DataFrame | Iterable[str] | None = None,
    *,
    check_units: bool = True,
) -> pd.DataFrame:
    """Load and validate an observation-trace CSV (``trial_id, t_s, tau_s, theta_x_per_s, d_ceil_m``).

    ``trials`` (a table from :func:`load_trials` or an iterable of ids), if given, must
    contain every ``trial_id`` in the trace. ``t_s`` must strictly increase within each
    trial (rows of different trials may interleave). A median sample interval of 5-20
    "seconds" is reported as milliseconds; any other rate far from 100 Hz only warns.
    """
    where = str(path)
    _, records, problems = _read_records(_open_text(path, "observation trace"), where, TRACE_COLUMNS)
    known: set[str] | None = None
    if trials is not None:
        known = {str(t) for t in (trials["trial_id"] if isinstance(trials, pd.DataFrame) else trials)}

    rows = []
    last: dict[str, tuple[float, int]] = {}  # trial_id -> (last t_s, its row)
    unknown: dict[str, list[int]] = {}
    for rec in records:
        row = _validated(TraceRow, rec, problems)
        rows.append(row)
        if known is not None and rec.cells["trial_id"] and rec.cells["trial_id"] not in known:
            unknown.setdefault(rec.cells["trial_id"], []).append(rec.row)
        if row is None:
            continue
        if row.trial_id in last and not row.t_s > last[row.trial_id][0]:
            prev_t, prev_row = last[row.trial_id]
            problems.append(
                f"{rec.label('t_s')}: time {row.t_s:g} s does not increase after {prev_t:g} s "
                f"(row {prev_row}); t_s must be strictly increasing within a trial"
            )
        else:
            last[row.trial_id] = (row.t_s, rec.row)
    for tid, at in unknown.items():
        problems.append(
            f"row {at[0]}, column 'trial_id': trial_id {tid!r} is not in the trial table "
            f"({len(at)} row(s), first at row {at[0]})"
        )
    _raise_if_any(where, problems)

    df = _frame(TraceRow, rows, records, [])
    for tid, grp in df.groupby("trial_id", sort=False):
        if len(grp) < 3:
            continue
        dt = float(np.median(np.diff(np.sort(grp["t_s"].to_numpy()))))
        if check_units and 5.0 <= dt <= 20.0:
            problems.append(
                f"trial_id {tid!r}, column 't_s': median step {dt:g} -- looks like milliseconds "
                f"(expected about {1 / TRACE_RATE_HZ:g} s at {TRACE_RATE_HZ:g} Hz)"
            )
        elif not 0.5 / TRACE_RATE_HZ <= dt <= 2.0 / TRACE_RATE_HZ:
            warnings.warn(
                f"{where}: trial_id {tid!r} is sampled at about {1 / dt:.3g} Hz, not "
                f"~{TRACE_RATE_HZ:g} Hz like the motion-capture stream",
                stacklevel=2,
            )
    _raise_if_any(where, problems)
    return df
