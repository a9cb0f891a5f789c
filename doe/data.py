"""Load a runs table (CSV or XLSX) and find its factors, with checks that name row and column.

Rows are numbered from 1 for the first data row (the header is not a row); a CSV
message also gives the file line. Factors come, in order of preference, from
``--factor`` specs, from a plan's ``<name>_coded`` columns (the actual values at coded
-1/+1 recovered from the pair), or from each remaining numeric column's min and max.
"""

from __future__ import annotations

import csv
import json
import os
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from doe.coding import Factor, check_not_reserved, check_unique, coded_name, parse_factor
from doe.errors import UserError

#: plan columns that are bookkeeping, never factors or responses
META_COLUMNS = ("std_order", "run_order", "block", "point_type", "run", "replicate", "seed",
                "seeds", "repetitions")


def read_table(path: str) -> pd.DataFrame:
    """A CSV (``.csv``, ``.txt``) or Excel (``.xlsx``) table, header in the first row."""
    if not os.path.exists(path):
        raise UserError(f"data file {path}: not found")
    ext = os.path.splitext(path)[1].lower()
    try:
        if ext in (".xlsx", ".xlsm"):
            df = pd.read_excel(path, engine="openpyxl")
        elif ext in (".csv", ".txt", ""):
            df = pd.read_csv(path, skipinitialspace=True)
        else:
            raise UserError(f"data file {path}: unsupported type {ext!r}; use .csv or .xlsx")
    except UserError:
        raise
    except zipfile.BadZipFile:
        raise UserError(f"data file {path}: not an Excel workbook (an .xlsx file is a zip archive); "
                        "save it again from Excel, or export it as CSV") from None
    except ImportError as exc:
        raise UserError(f"data file {path}: reading Excel needs openpyxl ({exc}); "
                        "pip install openpyxl, or export the sheet as CSV") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, ValueError, OSError, KeyError,
            UnicodeDecodeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UserError(f"data file {path}: cannot be read as a table ({first})") from None
    if ext != ".xlsx" and ext != ".xlsm":
        # pandas renames a repeated header (a, a.1): check the header as written
        with open(path, newline="", encoding="utf-8", errors="replace") as fh:
            header = next(csv.reader(fh), [])
        names = [h.strip() for h in header]
        seen = set()
        for name in names:
            if name and name in seen:
                raise UserError(f"data file {path}: column {name!r} appears twice")
            seen.add(name)
    df.columns = [str(c).strip() for c in df.columns]
    unnamed = [c for c in df.columns if c.startswith("Unnamed:")]
    if unnamed:
        raise UserError(f"data file {path}: a header cell is empty (column {df.columns.get_loc(unnamed[0]) + 1}); "
                        "give every column a name")
    dup = df.columns[df.columns.duplicated()]
    if len(dup):
        raise UserError(f"data file {path}: column {dup[0]!r} appears twice")
    if df.empty:
        raise UserError(f"data file {path}: no data rows")
    df.attrs["source"] = path
    return df


def _where(df: pd.DataFrame, i: int, col: str) -> str:
    src = df.attrs.get("source")
    prefix = f"{src}: " if src else ""
    return f"{prefix}row {i + 1} (line {i + 2}), column {col}"


def numeric_column(df: pd.DataFrame, col: str) -> np.ndarray:
    """A column as floats; a non-numeric or missing cell raises naming row and column."""
    if col not in df.columns:
        raise UserError(f"column {col!r} is not in the data (columns: {', '.join(df.columns)})")
    raw = df[col]
    num = pd.to_numeric(raw, errors="coerce")
    bad = num.isna().to_numpy() | ~np.isfinite(num.to_numpy(dtype=float))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        cell = raw.iloc[i]
        what = "the cell is empty" if pd.isna(cell) or str(cell).strip() == "" else f"{cell!r} is not a number"
        raise UserError(f"{_where(df, i, col)}: {what}; fix the cell or drop the row")
    return num.to_numpy(dtype=float)


@dataclass(frozen=True)
class FactorChoice:
    """The factors used and how each was found (``spec``, ``coded`` or ``minmax``)."""

    factors: tuple
    source: dict
    warnings: tuple = field(default=())


def _from_coded(df: pd.DataFrame, name: str) -> Factor:
    actual = numeric_column(df, name)
    coded = numeric_column(df, coded_name(name))
    if np.ptp(coded) == 0:
        raise UserError(f"column {coded_name(name)}: factor {name} does not vary (all {coded[0]:g}); "
                        "drop it or give --factor")
    slope, centre = np.polyfit(coded, actual, 1)
    resid = actual - (centre + slope * coded)
    if np.max(np.abs(resid)) > 1e-6 * max(1.0, np.max(np.abs(actual))) or slope <= 0:
        i = int(np.argmax(np.abs(resid)))
        raise UserError(f"{_where(df, i, coded_name(name))}: coded value {coded[i]:g} does not match "
                        f"{name}={actual[i]:g} on the same linear scale as the other rows; "
                        f"give --factor {name}=LOW:HIGH")
    # a CSV with 12-digit coded values (1.41421356237) leaves ~1e-11 noise on levels such
    # as 10 min; 10 significant digits is still far below any rig's precision
    return Factor(name, float(f"{centre - slope:.10g}"), float(f"{centre + slope:.10g}"))


def sidecar_path(path) -> Path:
    """The plan's JSON sidecar beside its CSV: ``<file>.json`` (doe.plan writes it)."""
    path = Path(path)
    return path.with_name(path.name + ".json")


def _sidecar_factors(df: pd.DataFrame) -> dict:
    """name -> (low, high, unit) from the plan's JSON sidecar (``<file>.json``, written by
    ``doe design``), if there is one."""
    src = df.attrs.get("source")
    if not src:
        return {}
    side = sidecar_path(src)
    try:
        meta = json.loads(side.read_text(encoding="utf-8")) if side.exists() else {}
        return {f["name"]: (float(f["low"]), float(f["high"]), str(f.get("unit") or ""))
                for f in meta.get("factors", []) if not f.get("categorical")}
    except (json.JSONDecodeError, UnicodeDecodeError, TypeError, KeyError, AttributeError, ValueError):
        return {}  # a damaged sidecar only costs the units; the table itself is intact


def choose_factors(df: pd.DataFrame, responses: Sequence[str], specs: Sequence[str | Factor] = (),
                   exclude: Sequence[str] = ()) -> FactorChoice:
    """Factors for an analysis; every factor column is checked numeric and varying."""
    responses = list(responses)
    warnings: list[str] = []
    source: dict = {}
    factors: list[Factor] = []
    if specs:
        for s in specs:
            f = s if isinstance(s, Factor) else parse_factor(s)
            check_not_reserved(f.name)
            if f.name not in df.columns:
                raise UserError(f"--factor {f.name}: no column {f.name!r} in the data "
                                f"(columns: {', '.join(df.columns)})")
            factors.append(f)
            source[f.name] = "spec"
    else:
        skip = set(responses) | set(META_COLUMNS) | set(exclude)
        coded_of = {c[: -len("_coded")] for c in df.columns if c.endswith("_coded")}
        names = [c for c in df.columns if c not in skip and not c.endswith("_coded")]
        planned = [c for c in names if c in coded_of]
        if planned:
            meta = _sidecar_factors(df)
            for c in planned:
                f = _from_coded(df, c)
                m = meta.get(c)
                scale = max(1.0, abs(f.low), abs(f.high))
                if m and abs(m[0] - f.low) < 1e-6 * scale and abs(m[1] - f.high) < 1e-6 * scale:
                    # the sidecar keeps the exact levels and the unit that a 12-digit CSV rounds off
                    f = Factor(f.name, m[0], m[1], m[2])
                factors.append(f)
                source[c] = "coded"
            rest = [c for c in names if c not in coded_of]
            if rest:
                warnings.append(f"columns {', '.join(rest)} are not plan factors (no _coded column) "
                                "and are ignored; name them with --factor to use them")
        else:
            for c in names:
                if not pd.api.types.is_numeric_dtype(df[c]):
                    numeric_column(df, c)  # raises with the bad cell
                values = numeric_column(df, c)
                lo, hi = float(values.min()), float(values.max())
                if lo == hi:
                    raise UserError(f"column {c}: factor {c} does not vary (all {lo:g}); drop the column "
                                    "or list the factors with --factor")
                factors.append(Factor(c, lo, hi))
                source[c] = "minmax"
                levels = np.unique(values)
                if levels.size == 5:
                    warnings.append(f"factor {c} has five levels: taking its min and max ({lo:g}, {hi:g}) as "
                                    f"coded -1/+1; for a central composite give --factor {c}=LOW:HIGH with "
                                    "the factorial levels")
            if factors:
                warnings.append("factors taken from min/max of columns " + ", ".join(f.name for f in factors))
    if not factors:
        raise UserError("no factor columns found: give --factor NAME=LOW:HIGH (one per factor)")
    check_unique(factors)
    for f in factors:
        if f.categorical:
            continue
        values = numeric_column(df, f.name)
        if np.ptp(values) == 0:
            raise UserError(f"column {f.name}: factor {f.name} does not vary (all {values[0]:g}); drop it")
    return FactorChoice(tuple(factors), source, tuple(warnings))


def check_response(df: pd.DataFrame, response: str) -> np.ndarray:
    """The response column; a missing column, empty or non-numeric cell raises."""
    if response not in df.columns:
        raise UserError(f"response column {response!r} is not in the data (columns: {', '.join(df.columns)})")
    return numeric_column(df, response)
