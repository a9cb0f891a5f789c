"""Least-squares fit of a response-surface model in coded units: ``fit_model -> RSMFit``.

The model matrix is built directly from term exponents (doe/terms.py), never from a
formula string. Columns, in order: ``Intercept``, the model terms, then nuisance
columns that are estimated but never predicted: sum-to-zero block effects (so a
prediction is for the average block) and, for a two-level factorial with centre
points fitted with a linear or 2FI model, Design-Expert's curvature column (1 at the
centre points, 0 elsewhere). ``coef`` and ``cov`` hold the Intercept and model terms
only; ``block_effects`` holds the rest.

Statistics are computed once, on first use (cached). Everything is in the analysed
scale (after any transform), except ``predict`` which returns response units.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd

from doe.coding import Factor, check_unique
from doe.dist import t_ppf
from doe.errors import UserError
from doe.files import write_atomic
from doe.jsonable import jsonable, records
from doe.matrix import ALIAS_TOL, LeastSquares, effect_columns, pure_error_groups, pure_error_ss, term_columns
from doe.terms import model_matrix, parents, resolve_model, term_name
from doe.transforms import NONE, Transform, parse_transform

SS_TYPES = ("partial", "sequential")
CURVATURE = ("separate", "pooled")
_CURVATURE: dict[str, bool | str] = {"separate": "auto", "pooled": False, "auto": "auto"}


# -- model matrices: doe/matrix.py ---------------------------------------------------
def is_two_level_with_centres(coded: np.ndarray, factors: Sequence[Factor]) -> bool:
    """All points at +-1 or at the centre (all 0), with at least one of each kind."""
    if any(f.categorical for f in factors) or coded.size == 0:
        return False
    c = np.asarray(coded, dtype=float)
    centre = np.all(np.abs(c) < 1e-9, axis=1)
    corner = np.all(np.abs(np.abs(c) - 1.0) < 1e-9, axis=1)
    return bool(centre.any() and corner.any() and np.all(centre | corner))


# -- the fitted surface (what `--save` stores and `doe optimize/predict` reuse) ---------
@dataclass(frozen=True)
class Surface:
    """A fitted polynomial in coded units: enough to predict with intervals.

    ``coef``/``cov``: Intercept first, then ``terms``; ``sigma`` the residual standard
    deviation and ``df_resid`` its degrees of freedom (analysed scale).
    """

    factors: tuple
    response: str
    terms: tuple
    coef: np.ndarray
    cov: np.ndarray
    sigma: float
    df_resid: int
    transform: Transform = NONE

    @property
    def term_names(self) -> list[str]:
        return ["Intercept"] + term_columns(np.zeros((1, len(self.factors))), self.terms, self.factors)[2]

    def model_matrix(self, coded) -> np.ndarray:
        x = np.atleast_2d(np.asarray(coded, dtype=float))
        if x.shape[1] != len(self.factors):
            raise UserError(f"predict: expected {len(self.factors)} coded columns "
                            f"({', '.join(f.name for f in self.factors)}), got {x.shape[1]}")
        T = term_columns(x, self.terms, self.factors)[0]
        return np.column_stack([np.ones(x.shape[0]), T])

    def predict(self, coded, level: float = 0.95) -> pd.DataFrame:
        """Prediction at coded points (m x k) with confidence and prediction intervals.

        ``pred`` and the interval ends are in response units (back-transformed when the
        fit used a transform); ``se_fit`` is in the analysed (transformed) scale.
        """
        if not 0 < level < 1:
            raise UserError(f"confidence level {level!r} must be between 0 and 1, e.g. 0.95")
        X = self.model_matrix(coded)
        eta = X @ self.coef
        se = np.sqrt(np.einsum("ij,jk,ik->i", X, self.cov, X))
        tq = t_ppf(0.5 + level / 2, self.df_resid) if self.df_resid > 0 else np.nan
        se_pi = np.sqrt(se ** 2 + self.sigma ** 2)
        inv = self.transform.inverse
        ends = [inv(eta - tq * se), inv(eta + tq * se), inv(eta - tq * se_pi), inv(eta + tq * se_pi)]
        # a decreasing transform (negative power) swaps the ends
        lo_ci, hi_ci = np.minimum(ends[0], ends[1]), np.maximum(ends[0], ends[1])
        lo_pi, hi_pi = np.minimum(ends[2], ends[3]), np.maximum(ends[2], ends[3])
        return pd.DataFrame({"pred": inv(eta), "se_fit": se, "ci_low": lo_ci, "ci_high": hi_ci,
                             "pi_low": lo_pi, "pi_high": hi_pi})

    def code_rows(self, rows) -> np.ndarray:
        """Coded matrix from actual values (a DataFrame or one mapping name -> value)."""
        if isinstance(rows, Mapping):
            rows = pd.DataFrame([dict(rows)])
        missing = [f.name for f in self.factors if f.name not in rows.columns]
        if missing:
            raise UserError(f"predict: missing factor value(s) {', '.join(missing)}")
        cols = []
        for f in self.factors:
            v = rows[f.name]
            if f.categorical:
                lv = [str(x) for x in f.levels]
                texts = [level_text(x) for x in v]
                bad = [x for x in texts if x not in lv]
                if bad:
                    raise UserError(f"predict: {f.name}={bad[0]!r} is not a level ({', '.join(lv)})")
                cols.append(np.array([lv.index(x) for x in texts], dtype=float))
            else:
                num = pd.to_numeric(v, errors="coerce")
                if num.isna().any():
                    raise UserError(f"predict: {f.name}={v[num.isna()].iloc[0]!r} is not a number")
                cols.append(f.to_coded(num.to_numpy(dtype=float)))
        return np.column_stack(cols)

    def predict_actual(self, rows, level: float = 0.95) -> pd.DataFrame:
        return self.predict(self.code_rows(rows), level=level)

    def to_dict(self) -> dict:
        return {"format": "graindoe.surface/1", "response": self.response,
                "factors": [f.to_dict() for f in self.factors],
                "terms": [list(map(int, t)) for t in self.terms],
                "term_names": self.term_names, "coef": self.coef.tolist(),
                "cov": self.cov.tolist(), "sigma": self.sigma, "df_resid": self.df_resid,
                "transform": self.transform.to_dict()}

    @classmethod
    def from_dict(cls, d: dict) -> Surface:
        if d.get("format") != "graindoe.surface/1":
            raise UserError("model file: not a graindoe model (format graindoe.surface/1); "
                            "make one with doe analyze --save")
        factors = []
        for f in d["factors"]:
            if f["categorical"]:
                factors.append(Factor(f["name"], unit=f["unit"], levels=tuple(f["levels"]), categorical=True))
            else:
                factors.append(Factor(f["name"], f["low"], f["high"], f["unit"], tuple(f["levels"])))
        return cls(tuple(factors), d["response"], tuple(tuple(t) for t in d["terms"]),
                   np.asarray(d["coef"], dtype=float), np.asarray(d["cov"], dtype=float),
                   float(d["sigma"]), int(d["df_resid"]), Transform.from_dict(d["transform"]))


def save_model(surface: Surface | RSMFit, path: str) -> None:
    """Write the fitted surface as JSON, atomically (temp file, then rename)."""
    s = surface.surface if isinstance(surface, RSMFit) else surface
    write_atomic(path, json.dumps(s.to_dict(), indent=1, allow_nan=True), what="model file")


def load_model(path: str) -> Surface:
    """Read a model saved by ``save_model`` / ``doe analyze --save``."""
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh)
    except FileNotFoundError:
        raise UserError(f"model file {path}: not found") from None
    except json.JSONDecodeError as exc:
        raise UserError(f"model file {path}: not valid JSON (line {exc.lineno}): {exc.msg}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"model file {path}: cannot be read ({type(exc).__name__}); is it a model "
                        "saved by doe analyze --save?") from None
    if not isinstance(d, dict):
        raise UserError(f"model file {path}: malformed (not a JSON object); re-create it with "
                        "doe analyze --save")
    try:
        return Surface.from_dict(d)
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        if isinstance(exc, UserError):
            raise
        raise UserError(f"model file {path}: malformed ({exc}); re-create it with doe analyze --save") from None


# -- the fit ------------------------------------------------------------------------
@dataclass(frozen=True)
class ColumnGroup:
    """Columns of the full design matrix that belong to one ANOVA source."""

    name: str
    kind: str  # "term", "block" or "curvature"
    cols: slice


class RSMFit:
    """Results of ``fit_model``: coefficients, ANOVA, statistics, diagnostics.

    Attributes: ``factors``, ``response``, ``terms``, ``term_names`` (coefficient names,
    Intercept first), ``n``, ``coded`` (n x k; categorical factors hold the level
    index), ``y`` (analysed scale), ``y_raw`` (response units), ``coef``/``cov``
    (Intercept and terms), ``sigma``, ``df_resid``, ``fitted``, ``residuals``,
    ``block_names``, ``block_effects``, ``curvature`` (bool), ``transform``,
    ``ss_type``, ``run_labels``.
    """

    def __init__(self, factors, response, terms, coded, y_raw, transform, block_labels,
                 ss_type, curvature, run_labels):
        self.factors = tuple(factors)
        self.response = response
        self.terms = list(terms)
        self.coded = np.asarray(coded, dtype=float)
        self.y_raw = np.asarray(y_raw, dtype=float)
        self.transform = transform
        self.ss_type = ss_type
        self.run_labels = list(run_labels)
        self.y = transform.forward(self.y_raw)
        self.n = self.y.size
        fnames = [f.name for f in self.factors]
        if any(f.categorical for f in self.factors):
            T, slices, names = term_columns(self.coded, self.terms, self.factors)
        else:  # one column per term, written straight into X below (no n x p copy)
            T, slices = None, [slice(i, i + 1) for i in range(len(self.terms))]
            names = [term_name(t, fnames) for t in self.terms]
        n_terms = T.shape[1] if T is not None else len(self.terms)
        self.term_names = ["Intercept"] + names
        groups = [ColumnGroup(term_name(t, fnames), "term", slice(1 + s.start, 1 + s.stop))
                  for t, s in zip(self.terms, slices)]
        blocks = []
        self.block_labels = list(block_labels) if block_labels is not None else None
        self.block_names: list = []
        p0 = 1 + n_terms
        if self.block_labels is not None:
            B, levels = effect_columns(self.block_labels)
            if B.shape[1]:  # a single block is no block effect
                self.block_names = levels
                blocks.append(B)
                groups.append(ColumnGroup("Block", "block", slice(p0, p0 + B.shape[1])))
                p0 += B.shape[1]
        self.curvature = bool(curvature)
        if self.curvature:
            centre = np.all(np.abs(self.coded) < 1e-9, axis=1).astype(float)
            blocks.append(centre[:, None])
            groups.append(ColumnGroup("Curvature", "curvature", slice(p0, p0 + 1)))
        p = 1 + n_terms + sum(b.shape[1] for b in blocks)
        self.X = np.empty((self.n, p))
        self.X[:, 0] = 1.0
        if T is None:
            model_matrix(self.coded, self.terms, intercept=False, out=self.X[:, 1:1 + n_terms])
        else:
            self.X[:, 1:1 + n_terms] = T
        col = 1 + n_terms
        for b in blocks:
            self.X[:, col:col + b.shape[1]] = b
            col += b.shape[1]
        self.groups = groups
        self.p_model = 1 + n_terms
        col_names = self.term_names + [f"Block[{b}]" for b in self.block_names[:-1]] + \
            (["Curvature"] if self.curvature else [])
        if self.n < p:
            extra = " and nuisance columns" if p > self.p_model else ""
            raise UserError(f"{self.n} runs but the model needs {p} coefficients "
                            f"(Intercept, {len(self.terms)} terms{extra}): "
                            "use a smaller model or add runs")
        q, r = np.linalg.qr(self.X)
        # the rank decision on unit-length columns: |R_jj| / |x_j| is the part of column j
        # orthogonal to the columns before it, whatever its units (doe/matrix.py)
        norms = np.sqrt(np.einsum("ij,ij->j", self.X, self.X))  # (no n x p temporary)
        with np.errstate(divide="ignore", invalid="ignore"):
            part = np.where(norms > 0, np.abs(np.diag(r)) / norms, 0.0)
        bad = np.flatnonzero(~(part > ALIAS_TOL))
        alias = col_names[int(bad[0])] if bad.size else None
        if alias is not None:
            raise UserError(f"model is aliased: {alias} cannot be estimated apart from the terms before it "
                            "with these runs; drop it or use a smaller model (see the fit summary)")
        self.q, self.r = q, r
        qty = q.T @ self.y
        beta = np.linalg.solve(r, qty)
        rinv = np.linalg.solve(r, np.eye(p))
        self.xtx_inv = rinv @ rinv.T
        self.leverage = np.einsum("ij,ij->i", q, q)
        self.fitted = self.X @ beta
        self.residuals = self.y - self.fitted
        self.df_resid = self.n - p
        self.sse = float(self.residuals @ self.residuals)
        self.sigma = float(np.sqrt(self.sse / self.df_resid)) if self.df_resid > 0 else float("nan")
        self.coef_full = beta
        self.cov_full = self.sigma ** 2 * self.xtx_inv
        m = self.p_model
        self.coef = beta[:m].copy()
        self.cov = self.cov_full[:m, :m].copy()
        nb = max(len(self.block_names) - 1, 0)
        self.block_effects = {f"Block[{b}]": float(v) for b, v in zip(self.block_names[:-1], beta[m:m + nb])}
        if self.block_names:  # sum-to-zero: the last block's effect is minus the others'
            self.block_effects[f"Block[{self.block_names[-1]}]"] = -float(sum(self.block_effects.values()))
        self._anova: dict = {}

    @cached_property
    def ls(self) -> LeastSquares:
        """``[X y]`` compressed once: every sum of squares of the ANOVA comes from it."""
        return LeastSquares.from_qr(self.r, self.q.T @ self.y, self.sse)

    @cached_property
    def pure_error(self) -> tuple[float, int]:
        """(SS, df) of runs repeated at identical settings within a block."""
        return pure_error_ss(self.y, pure_error_groups(self.coded, self.block_labels))

    def columns(self, kinds) -> np.ndarray:
        """Column indices of the Intercept and the groups of the given kinds."""
        keep = np.zeros(self.X.shape[1], dtype=bool)
        keep[0] = True
        for g in self.groups:
            if g.kind in kinds:
                keep[g.cols] = True
        return np.flatnonzero(keep)

    # -- prediction ---------------------------------------------------------------
    @cached_property
    def surface(self) -> Surface:
        return Surface(self.factors, self.response, tuple(self.terms), self.coef, self.cov,
                       self.sigma, self.df_resid, self.transform)

    def predict(self, coded, level: float = 0.95) -> pd.DataFrame:
        return self.surface.predict(coded, level)

    def predict_actual(self, rows, level: float = 0.95) -> pd.DataFrame:
        return self.surface.predict_actual(rows, level)

    # -- statistics (cached) -------------------------------------------------------
    def anova(self, ss_type: str | None = None) -> pd.DataFrame:
        from doe.anova import anova_table

        key = ss_type or self.ss_type
        if key not in self._anova:
            self._anova[key] = anova_table(self, key)
        return self._anova[key].copy()

    @cached_property
    def lack_of_fit_note(self) -> str:
        ss_pe, df_pe = self.pure_error
        if df_pe == 0:
            return "no replicated points: lack of fit cannot be tested"
        if self.df_resid - df_pe == 0:
            return "lack of fit has 0 degrees of freedom: the model fits every distinct point"
        return ""

    @cached_property
    def _fit_stats(self) -> dict:
        from doe.anova import fit_statistics

        return fit_statistics(self)

    def fit_stats(self) -> dict:
        return dict(self._fit_stats)

    @cached_property
    def _coefficients(self) -> pd.DataFrame:
        from doe.anova import coefficient_table

        return coefficient_table(self)

    def coefficients(self, level: float = 0.95) -> pd.DataFrame:
        if level != 0.95:
            from doe.anova import coefficient_table

            return coefficient_table(self, level)
        return self._coefficients.copy()

    @cached_property
    def _equation_actual(self) -> pd.DataFrame:
        from doe.anova import actual_equation

        return actual_equation(self)

    def equation_actual(self) -> pd.DataFrame:
        return self._equation_actual.copy()

    def equation_coded(self) -> pd.DataFrame:
        return pd.DataFrame({"term": self.term_names, "coef": self.coef})

    @cached_property
    def _diagnostics(self) -> pd.DataFrame:
        from doe.diagnostics import run_diagnostics

        return run_diagnostics(self)

    def diagnostics(self) -> pd.DataFrame:
        return self._diagnostics.copy()

    @property
    def press(self) -> float:
        return self._fit_stats["press"]

    def is_hierarchical(self) -> bool:
        have = set(self.terms)
        return all(set(parents(t)) <= have for t in self.terms)

    def to_dict(self, diagnostics_as=None) -> dict:
        """The JSON object of ``doe analyze --json`` (NaN becomes None); ``diagnostics_as``:
        a value to stand in for the per-run rows (``Analysis.json_chunks`` writes them)."""
        out = {
            "n": self.n, "response": self.response,
            "factors": [f.to_dict() for f in self.factors],
            "transform": self.transform.label,
            "model_terms": self.term_names[1:],
            "ss_type": self.ss_type,
            "anova": records(self.anova()),
            "lack_of_fit_note": self.lack_of_fit_note,
            "fit": jsonable(self.fit_stats()),
            "coefficients": records(self.coefficients()),
            "equation_coded": records(self.equation_coded()),
            "equation_actual": records(self.equation_actual()),
            "diagnostics": records(self.diagnostics()) if diagnostics_as is None else diagnostics_as,
        }
        if self.block_names:
            out["blocks"] = [str(b) for b in self.block_names]
            out["block_effects"] = jsonable(self.block_effects)
        if self.curvature:
            out["curvature"] = True
        return out


def level_text(v) -> str:
    """A categorical cell as its level name (``2.0`` read from a CSV matches level ``2``)."""
    if isinstance(v, (float, np.floating)) and float(v).is_integer():
        return str(int(v))
    return str(v).strip()


def code_data(data: pd.DataFrame, factors: Sequence[Factor]) -> np.ndarray:
    """Coded matrix of the factors' actual columns; names the bad row and column."""
    cols = []
    for f in factors:
        if f.name not in data.columns:
            raise UserError(f"factor column {f.name!r} is not in the data "
                            f"(columns: {', '.join(map(str, data.columns))})")
        v = data[f.name]
        if f.categorical:
            lv = [str(x) for x in f.levels]
            s = v.map(level_text)
            bad = ~s.isin(lv)
            if bad.any():
                i = int(np.flatnonzero(bad.to_numpy())[0])
                raise UserError(f"row {i + 1}, column {f.name}: {v.iloc[i]!r} is not a level of {f.name} "
                                f"({', '.join(lv)})")
            cols.append(np.array([lv.index(x) for x in s], dtype=float))
            continue
        num = pd.to_numeric(v, errors="coerce")
        bad = num.isna() | ~np.isfinite(num.astype(float))
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise UserError(f"row {i + 1}, column {f.name}: {v.iloc[i]!r} is not a number")
        cols.append(f.to_coded(num.to_numpy(dtype=float)))
    return np.column_stack(cols) if cols else np.empty((len(data), 0))


def fit_model(data: pd.DataFrame, response: str, factors: Sequence[Factor],
              model: str | Sequence[str] = "quadratic", block: str | None = None,
              transform: str | Transform | None = None, ss_type: str = "partial",
              curvature: bool | str = "auto") -> RSMFit:
    """Fit ``response`` on the factors (actual values in ``data``) in coded units.

    ``model``: ``mean``, ``linear``, ``2fi``, ``quadratic``, ``cubic`` or a list of term
    names (``A``, ``A:B``, ``A^2``...). ``block``: a column whose levels enter as block
    effects. ``transform``: see doe/transforms.py. ``ss_type``: ``partial`` (type III,
    the default) or ``sequential`` (type I) for the ANOVA term rows. ``curvature``:
    ``auto`` adds Design-Expert's curvature column when a two-level factorial with
    centre points is fitted without square terms (also spelled ``separate``);
    ``pooled`` (or False) leaves curvature in lack of fit, as R's rsm does.
    """
    factors = list(factors)
    check_unique(factors)
    if ss_type not in SS_TYPES:
        raise UserError(f"unknown sum-of-squares type {ss_type!r}: use partial or sequential")
    if response not in data.columns:
        raise UserError(f"response column {response!r} is not in the data "
                        f"(columns: {', '.join(map(str, data.columns))})")
    if response in [f.name for f in factors]:
        raise UserError(f"{response!r} is both a factor and the response")
    names = [f.name for f in factors]
    terms = resolve_model(model, names)
    cat = [j for j, f in enumerate(factors) if f.categorical]
    if cat and isinstance(model, str) and "," not in model:
        # a named order is polynomial in the numeric factors; categorical ones enter linearly
        terms = [t for t in terms if all(t[j] <= 1 for j in cat)]
    coded = code_data(data, factors)
    yv = pd.to_numeric(data[response], errors="coerce")
    bad = yv.isna().to_numpy() | ~np.isfinite(yv.to_numpy(dtype=float))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise UserError(f"row {i + 1}, column {response}: response {data[response].iloc[i]!r} is missing or not "
                        "a number; fill it in or drop the row")
    y = yv.to_numpy(dtype=float)
    if y.size and np.ptp(y) == 0:
        raise UserError(f"response {response!r} is {y[0]:g} in every run: there is no variation to model")
    tr = parse_transform(transform, y)
    tr.check(y, where=f"column {response}")
    labels = None
    if block is not None:
        if block not in data.columns:
            raise UserError(f"block column {block!r} is not in the data (columns: {', '.join(map(str, data.columns))})")
        if data[block].isna().any():
            i = int(np.flatnonzero(data[block].isna().to_numpy())[0])
            raise UserError(f"row {i + 1}, column {block}: block label is missing")
        labels = [str(v) for v in data[block]]
    curvature = _CURVATURE.get(curvature, curvature) if isinstance(curvature, str) else curvature
    if curvature not in ("auto", True, False):
        raise UserError(f"--curvature {curvature!r}: use separate (Design-Expert's Curvature row) or "
                        "pooled (curvature left in lack of fit, as R's rsm)")
    if curvature == "auto":
        curvature = (is_two_level_with_centres(coded, factors)
                     and all(max(t) <= 1 for t in terms) and len(terms) > 0)
    run_labels = data["run_order"].tolist() if "run_order" in data.columns else list(range(1, len(data) + 1))
    return RSMFit(factors, response, terms, coded, y, tr, labels, ss_type, bool(curvature), run_labels)
