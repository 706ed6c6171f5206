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

Empty cells are allowed only in optional columns. Unknown extra columns are kept as text.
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
import io
import json
import math
import os
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from invland_lib.facts import paper_trials_path
from invland_lib.provenance import provenance, write_text_atomic

__all__ = [
    "REQUIRED_COLUMNS",
    "OPTIONAL_COLUMNS",
    "TRACE_COLUMNS",
    "OUTCOMES",
    "MAX_REPORTED",
    "TrialLogError",
    "outcome",
    "load_trials",
    "load_trace",
    "paper_trials",
    "read_trials_provenance",
    "write_trials",
]

REQUIRED_COLUMNS: tuple[str, ...] = ("trial_id", "V_mps", "phi_deg", "pads_attached", "body_contact")
OPTIONAL_COLUMNS: tuple[str, ...] = ("tau_trg_s", "my_nmm", "source", "notes")
TRACE_COLUMNS: tuple[str, ...] = ("trial_id", "t_s", "tau_s", "theta_x_per_s", "d_ceil_m")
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

_TRUE = frozenset({"true", "1", "yes"})
_FALSE = frozenset({"false", "0", "no"})


# --------------------------------------------------------------------------------------
# outcome rule
# --------------------------------------------------------------------------------------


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
# error collection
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


@dataclass
class _Problems:
    where: str
    items: list[str] = field(default_factory=list)

    def add(self, msg: str) -> None:
        self.items.append(msg)

    def raise_if_any(self) -> None:
        if self.items:
            raise TrialLogError(self.where, self.items)


@dataclass(frozen=True)
class _Record:
    row: int  # 1-based data row (first record after the header is 1)
    line: int  # 1-based physical line in the file where the record ends
    cells: dict[str, str]

    def label(self, column: str | None = None) -> str:
        tid = self.cells.get("trial_id", "").strip()
        s = f"row {self.row} (line {self.line}"
        s += f", trial_id {tid!r})" if tid else ")"
        return s + (f", column {column!r}" if column else "")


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


def _read_records(text: str, probs: _Problems) -> tuple[list[str], list[_Record]]:
    _, text = _strip_comments(text)
    reader = csv.reader(io.StringIO(text, newline=""))
    header: list[str] | None = None
    records: list[_Record] = []
    try:
        for raw in reader:
            if not raw or all(not c.strip() for c in raw):
                continue  # blank lines carry no data; line numbers still stay right
            if header is None:
                header = [c.strip() for c in raw]
                dupes = sorted({c for c in header if header.count(c) > 1})
                if dupes:
                    probs.add(f"header: duplicate column name(s) {dupes}")
                if any(not c for c in header):
                    probs.add("header: empty column name")
                continue
            row_no = len(records) + 1
            if len(raw) != len(header):
                probs.add(
                    f"row {row_no} (line {reader.line_num}): expected {len(header)} fields, "
                    f"got {len(raw)} (unquoted comma in a text field?)"
                )
                continue
            records.append(_Record(row_no, reader.line_num, dict(zip(header, raw))))
    except csv.Error as exc:
        probs.add(f"line {reader.line_num}: malformed CSV ({exc})")
    if header is None:
        probs.add("file is empty (no header line)")
        header = []
    return header, records


def _check_columns(header: list[str], required: Iterable[str], probs: _Problems) -> None:
    missing = [c for c in required if c not in header]
    if not missing:
        return
    hints = []
    for c in missing:
        close = difflib.get_close_matches(c, header, n=1, cutoff=0.6)
        close += [h for h in header if h.lower() == c.lower() and h not in close]
        if close:
            hints.append(f"{c!r} (found {close[0]!r} -- names are case-sensitive and carry the unit)")
    msg = f"missing required column(s): {', '.join(repr(c) for c in missing)}"
    if hints:
        msg += "; did you mean: " + "; ".join(hints)
    probs.add(msg)
    probs.raise_if_any()  # per-cell checks are meaningless without the columns


# --------------------------------------------------------------------------------------
# cell parsers: return the parsed value, or None after recording a problem
# --------------------------------------------------------------------------------------


def _parse_float(
    rec: _Record,
    col: str,
    probs: _Problems,
    *,
    required: bool,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hint: str = "",
) -> float | None:
    raw = rec.cells.get(col, "").strip()
    if raw == "":
        if required:
            probs.add(f"{rec.label(col)}: missing value (column is required)")
            return None
        return math.nan
    try:
        val = float(raw)
    except ValueError:
        probs.add(f"{rec.label(col)}: {raw!r} is not a number")
        return None
    if math.isnan(val):
        if required:
            probs.add(f"{rec.label(col)}: NaN in a required column")
            return None
        return math.nan
    if math.isinf(val):
        probs.add(f"{rec.label(col)}: {raw!r} is not finite")
        return None
    too_low = lo is not None and (val <= lo if lo_open else val < lo)
    too_high = hi is not None and val > hi
    if too_low or too_high:
        lo_s = "" if lo is None else (f"> {lo:g}" if lo_open else f">= {lo:g}")
        hi_s = "" if hi is None else f"<= {hi:g}"
        rng = " and ".join(s for s in (lo_s, hi_s) if s)
        probs.add(f"{rec.label(col)}: {val:g} out of range (must be {rng}){hint and '; ' + hint}")
        return None
    return val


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


def _raw_float(rec: _Record, col: str) -> float | None:
    try:
        return float(rec.cells.get(col, "").strip())
    except ValueError:
        return None


def _parse_pads(rec: _Record, probs: _Problems) -> int | None:
    col = "pads_attached"
    val = _parse_float(rec, col, probs, required=True)
    if val is None:
        return None
    if val != int(val):
        probs.add(f"{rec.label(col)}: {val:g} is not a whole number of pads")
        return None
    if not PADS_RANGE[0] <= val <= PADS_RANGE[1]:
        probs.add(f"{rec.label(col)}: {int(val)} out of range (the robot has 4 legs: 0..4)")
        return None
    return int(val)


def _parse_bool(rec: _Record, col: str, probs: _Problems) -> bool | None:
    raw = rec.cells.get(col, "").strip()
    low = raw.lower()
    if low in _TRUE:
        return True
    if low in _FALSE:
        return False
    what = "missing value (column is required)" if raw == "" else f"{raw!r} is not a boolean"
    probs.add(f"{rec.label(col)}: {what}; use true/false, 1/0 or yes/no")
    return None


# --------------------------------------------------------------------------------------
# trial table
# --------------------------------------------------------------------------------------


def _parse_trials(text: str, where: str, check_units: bool) -> pd.DataFrame:
    probs = _Problems(where)
    header, records = _read_records(text, probs)
    _check_columns(header, REQUIRED_COLUMNS, probs)

    out: dict[str, list] = {c: [] for c in REQUIRED_COLUMNS + OPTIONAL_COLUMNS}
    extras = [c for c in header if c not in out and c != "outcome"]
    for c in extras:
        out[c] = []
    seen: dict[str, int] = {}
    ok_records: list[_Record] = []

    for rec in records:
        n_before = len(probs.items)
        tid = rec.cells["trial_id"].strip()
        if not tid:
            probs.add(f"{rec.label('trial_id')}: missing value (column is required)")
        elif tid in seen:
            probs.add(f"{rec.label('trial_id')}: duplicate trial_id {tid!r} (first used in row {seen[tid]})")
        else:
            seen[tid] = rec.row

        raw_v = _raw_float(rec, "V_mps")
        v = _parse_float(
            rec,
            "V_mps",
            probs,
            required=True,
            lo=0.0,
            hi=V_MAX_MPS,
            lo_open=True,
            hint=_speed_hint(raw_v) if raw_v is not None else "",
        )
        raw_phi = _raw_float(rec, "phi_deg")
        phi = _parse_float(
            rec,
            "phi_deg",
            probs,
            required=True,
            lo=PHI_RANGE_DEG[0],
            hi=PHI_RANGE_DEG[1],
            hint=_phi_hint(raw_phi) if raw_phi is not None else "",
        )
        pads = _parse_pads(rec, probs)
        body = _parse_bool(rec, "body_contact", probs)
        raw_tau = _raw_float(rec, "tau_trg_s")
        tau = _parse_float(
            rec,
            "tau_trg_s",
            probs,
            required=False,
            lo=TAU_RANGE_S[0],
            hi=TAU_RANGE_S[1],
            hint="looks like milliseconds" if raw_tau is not None and raw_tau > TAU_RANGE_S[1] else "",
        )
        my = _parse_float(
            rec,
            "my_nmm",
            probs,
            required=False,
            lo=MY_RANGE_NMM[0],
            hi=MY_RANGE_NMM[1],
            hint="My is in N mm (0..8 commanded; about 9.6 N mm is the physical maximum)",
        )

        if "outcome" in rec.cells and pads is not None and body is not None:
            given = rec.cells["outcome"].strip()
            expect = outcome(pads, body)
            if given and given != expect:
                probs.add(
                    f"{rec.label('outcome')}: {given!r} disagrees with pads_attached={pads}, "
                    f"body_contact={str(body).lower()} (rule gives {expect!r})"
                )

        if len(probs.items) > n_before:
            continue
        ok_records.append(rec)
        for c, val in (
            ("trial_id", tid),
            ("V_mps", v),
            ("phi_deg", phi),
            ("pads_attached", pads),
            ("body_contact", body),
            ("tau_trg_s", tau),
            ("my_nmm", my),
        ):
            out[c].append(val)
        for c in ("source", "notes", *extras):
            out[c].append(rec.cells.get(c, "").strip())

    # File-level unit heuristics: only meaningful once the cells themselves parsed.
    if check_units and ok_records and not probs.items:
        phis = np.asarray(out["phi_deg"], dtype=float)
        if np.all(phis <= math.pi / 2 + 1e-9):
            rows = _row_list(ok_records)
            probs.add(
                f"column 'phi_deg', {rows}: every value is <= pi/2 (max {phis.max():g}) -- looks like "
                "radians; convert with numpy.degrees (or pass check_units=False if real)"
            )
        mys = np.asarray(out["my_nmm"], dtype=float)
        finite = mys[np.isfinite(mys)]
        if finite.size and np.all((finite > 0) & (finite <= 0.0101)):
            rows = _row_list([r for r, m in zip(ok_records, mys) if np.isfinite(m)])
            probs.add(
                f"column 'my_nmm', {rows}: every value is <= 0.01 -- looks like N m; multiply by 1000 "
                "for N mm (or pass check_units=False if real)"
            )
    probs.raise_if_any()

    df = pd.DataFrame(
        {
            "trial_id": pd.Series(out["trial_id"], dtype="str"),
            "V_mps": pd.Series(out["V_mps"], dtype="float64"),
            "phi_deg": pd.Series(out["phi_deg"], dtype="float64"),
            "pads_attached": pd.Series(out["pads_attached"], dtype="int64"),
            "body_contact": pd.Series(out["body_contact"], dtype="bool"),
            "tau_trg_s": pd.Series(out["tau_trg_s"], dtype="float64"),
            "my_nmm": pd.Series(out["my_nmm"], dtype="float64"),
            **{c: pd.Series(out[c], dtype="str") for c in ("source", "notes", *extras)},
        }
    )
    df["outcome"] = pd.Series([outcome(p, b) for p, b in zip(out["pads_attached"], out["body_contact"])], dtype="str")
    return df


def _row_list(records: list[_Record]) -> str:
    # Same "row N (trial_id ...)" wording as per-cell messages, so one grep finds both.
    shown = [f"row {r.row} (trial_id {r.cells['trial_id'].strip()!r})" for r in records[:10]]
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
    text = _open_text(path, "observation trace")
    probs = _Problems(where)
    header, records = _read_records(text, probs)
    _check_columns(header, TRACE_COLUMNS, probs)

    known: set[str] | None = None
    if trials is not None:
        ids = trials["trial_id"] if isinstance(trials, pd.DataFrame) else trials
        known = {str(t) for t in ids}

    out: dict[str, list] = {c: [] for c in TRACE_COLUMNS}
    last: dict[str, tuple[float, int]] = {}  # trial_id -> (last t_s, its row)
    unknown: dict[str, list[int]] = {}
    for rec in records:
        n_before = len(probs.items)
        tid = rec.cells["trial_id"].strip()
        if not tid:
            probs.add(f"{rec.label('trial_id')}: missing value (column is required)")
        elif known is not None and tid not in known:
            unknown.setdefault(tid, []).append(rec.row)
        t = _parse_float(rec, "t_s", probs, required=True)
        raw_tau = _raw_float(rec, "tau_s")
        tau = _parse_float(
            rec,
            "tau_s",
            probs,
            required=True,
            lo=TAU_RANGE_S[0],
            hi=TAU_RANGE_S[1],
            hint=(
                "looks like milliseconds"
                if raw_tau is not None and raw_tau > TAU_RANGE_S[1]
                else "clamp tau to [0, 10] s as the emulated sensor does"
            ),
        )
        th = _parse_float(rec, "theta_x_per_s", probs, required=True)
        raw_d = _raw_float(rec, "d_ceil_m")
        d = _parse_float(
            rec,
            "d_ceil_m",
            probs,
            required=True,
            lo=D_CEIL_RANGE_M[0],
            hi=D_CEIL_RANGE_M[1],
            hint="looks like mm or cm" if raw_d is not None and raw_d > D_CEIL_RANGE_M[1] else "",
        )
        if t is not None and tid:
            if tid in last and not t > last[tid][0]:
                prev_t, prev_row = last[tid]
                probs.add(
                    f"{rec.label('t_s')}: time {t:g} s does not increase after {prev_t:g} s "
                    f"(row {prev_row}); t_s must be strictly increasing within a trial"
                )
            else:
                last[tid] = (t, rec.row)
        if len(probs.items) > n_before:
            continue
        for c, val in zip(TRACE_COLUMNS, (tid, t, tau, th, d)):
            out[c].append(val)
    for tid, rows in unknown.items():
        first = rows[0]
        probs.add(
            f"row {first}, column 'trial_id': trial_id {tid!r} is not in the trial table "
            f"({len(rows)} row(s), first at row {first})"
        )
    probs.raise_if_any()

    df = pd.DataFrame(
        {
            "trial_id": pd.Series(out["trial_id"], dtype="str"),
            **{c: pd.Series(out[c], dtype="float64") for c in TRACE_COLUMNS[1:]},
        }
    )
    _check_rate(df, where, probs, check_units)
    return df


def _check_rate(df: pd.DataFrame, where: str, probs: _Problems, check_units: bool) -> None:
    for tid, grp in df.groupby("trial_id", sort=False):
        if len(grp) < 3:
            continue
        dt = float(np.median(np.diff(np.sort(grp["t_s"].to_numpy()))))
        if check_units and 5.0 <= dt <= 20.0:
            probs.add(
                f"trial_id {tid!r}, column 't_s': median step {dt:g} -- looks like milliseconds "
                f"(expected about {1 / TRACE_RATE_HZ:g} s at {TRACE_RATE_HZ:g} Hz)"
            )
        elif not 0.5 / TRACE_RATE_HZ <= dt <= 2.0 / TRACE_RATE_HZ:
            warnings.warn(
                f"{where}: trial_id {tid!r} is sampled at about {1 / dt:.3g} Hz, not "
                f"~{TRACE_RATE_HZ:g} Hz like the motion-capture stream",
                stacklevel=3,
            )
    probs.raise_if_any()
