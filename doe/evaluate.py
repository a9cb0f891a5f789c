"""Design evaluation before any run is made: what a model can learn from a plan.

For a plan and a model (``doe.terms``): degrees of freedom (model, blocks, residual,
lack of fit, pure error), VIF per term, leverage per run, D-efficiency, scaled
prediction variance SPV(x) = N f(x)'(X'X)^-1 f(x) (sigma^2 = 1) at the centre, at
distance 1 and at the corners, a fraction-of-design-space (FDS) summary, a
rotatability check (SPV constant on spheres) and an orthogonality check, and the
terms that cannot be estimated (aliased with earlier ones).

Conventions (as Design-Expert): everything in coded units; VIF is the diagonal of the
inverse correlation matrix of the model columns (1 = orthogonal); D-efficiency is
|X'X|^(1/p) / N, which is 1 for an orthogonal two-level design at +-1; blocks enter as
p_b - 1 sum-to-zero (effect) columns ahead of the terms, made orthogonal to each other
and scaled to length sqrt(N) like a +-1 column, so an orthogonally blocked design is
orthogonal with D-efficiency 1 (0/1 indicators would correlate and lower both). Pure
error counts replicates within a block, as the analysis does (doe.analysis), so the
planned pure-error df are the ones the analysis will have. ``leverage`` is per run in
standard order (``leverage_order``); ``leverage_run_order`` gives it in run order.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from doe.errors import UserError
from doe.terms import model_matrix, resolve_model, term_names

_TOL = 1e-9
FDS_FRACTIONS = (0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 0.95, 1.0)


@dataclass(frozen=True)
class DesignEvaluation:
    """Evaluation of a plan for one model (coded units; SPV is dimensionless)."""

    runs: int
    model: str
    terms: tuple                      # estimable terms, Intercept first
    aliased: dict                     # term -> the estimable combination it equals
    df_model: int
    df_blocks: int
    df_residual: int
    df_lack_of_fit: int
    df_pure_error: int
    vif: dict                         # term -> VIF (Intercept excluded)
    std_error: dict                   # term -> standard error of its coefficient, sigma units
    power: dict                       # term -> power of its t-test at 5% for the signal below
    signal_to_noise: float            # signal / sigma used for ``power``
    leverage: tuple                   # per run, standard order (leverage_order)
    d_efficiency: float
    spv_center: float
    spv_radius1: dict                 # min / mean / max over directions at distance 1
    spv_corners: dict                 # min / mean / max over the cube's corners
    fds: dict                         # fraction of design space -> SPV quantile
    fds_region: str                   # "cube" or "sphere r=..."
    rotatable: bool
    rotatability_spread: float        # max over radii of (max - min) / mean SPV on a sphere
    orthogonal: bool
    max_correlation: float
    correlated_pairs: tuple           # (term, term, r) with |r| > 1e-8, worst first
    warnings: tuple = field(default_factory=tuple)
    leverage_run_order: tuple = ()    # the same leverages in run order (the plan CSV's row order)
    leverage_order: str = "standard order (std_order 1..N)"

    def to_frame(self) -> pd.DataFrame:
        """One row per model term: estimable, VIF, aliased-with."""
        rows = [{"term": t, "estimable": True, "std_error": self.std_error[t], "vif": self.vif.get(t, np.nan),
                 "power": self.power.get(t, np.nan), "aliased_with": ""} for t in self.terms]
        rows += [{"term": t, "estimable": False, "std_error": np.inf, "vif": np.inf, "power": np.nan,
                  "aliased_with": c} for t, c in self.aliased.items()]
        frame = pd.DataFrame(rows, columns=["term", "estimable", "std_error", "vif", "power", "aliased_with"])
        # R_i^2 of each term on the others, as Design-Expert lists it beside VIF
        frame.insert(4, "r_squared", 1.0 - 1.0 / frame["vif"])
        return frame

    def runs_frame(self) -> pd.DataFrame:
        return pd.DataFrame({"std_order": np.arange(1, self.runs + 1), "leverage": self.leverage})

    def to_dict(self) -> dict:
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["terms"] = list(self.terms)
        out["leverage"] = list(self.leverage)
        out["leverage_run_order"] = list(self.leverage_run_order)
        out["correlated_pairs"] = [list(p) for p in self.correlated_pairs]
        out["warnings"] = list(self.warnings)
        out["vif"] = {k: (None if not np.isfinite(v) else v) for k, v in self.vif.items()}
        out["fds"] = {str(k): v for k, v in self.fds.items()}
        out["power"] = {k: (None if not np.isfinite(v) else v) for k, v in self.power.items()}
        return out


def _estimable(x: np.ndarray, names: list[str]):
    """Indices of columns independent of the ones before them; aliases of the rest."""
    from doe.matrix import independent_columns

    keep, aliased = independent_columns(x), {}
    for j in range(x.shape[1]):
        if j not in keep:
            before = [i for i in keep if i < j]
            coef, *_ = np.linalg.lstsq(x[:, before], x[:, j], rcond=None)
            parts = [_scaled(c, names[i]) for c, i in zip(coef, before) if abs(c) > 1e-8]
            aliased[names[j]] = " ".join(parts).lstrip("+ ") if parts else "0"
    return keep, aliased


def _scaled(c: float, name: str) -> str:
    sign = "-" if c < 0 else "+"
    size = abs(c)
    return f"{sign} {name}" if abs(size - 1) < 1e-8 else f"{sign} {size:.4g} {name}"


def _block_columns(block: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Sum-to-zero block columns, orthonormalised among themselves and scaled to length sqrt(N)."""
    labels = [str(b) for b in block.tolist()]
    levels = sorted(set(labels), key=lambda v: (len(v), v))
    if len(levels) < 2:
        return np.empty((len(block), 0)), []
    E = _effect_in(labels, levels)
    # centred, so the blocks stay apart from the intercept with unequal block sizes too
    q, _ = np.linalg.qr(E - E.mean(axis=0))
    return q * np.sqrt(len(block)), [f"Block {b}" for b in levels[1:]]


def _effect_in(labels, levels) -> np.ndarray:
    idx = np.array([levels.index(lab) for lab in labels])
    E = (idx[:, None] == np.arange(len(levels) - 1)[None, :]).astype(float)
    E[idx == len(levels) - 1] = -1.0
    return E


def _directions(rng, m, k):
    d = rng.standard_normal((m, k))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def term_power(x: np.ndarray, minv: np.ndarray, df_residual: int, signal_to_noise: float,
               alpha: float = 0.05) -> np.ndarray:
    """Power of each coefficient's two-sided t-test (equivalently F(1, df)) at level ``alpha``.

    The signal is the change in the response, in sigma units, as the term's column moves
    over its range in the design (-1 to +1 for A and A:B, 0 to 1 for A^2):
    beta = signal / range, noncentrality lambda = beta^2 / (X'X)^-1_jj.
    """
    from scipy import stats

    if df_residual <= 0:
        return np.full(x.shape[1], np.nan)
    ranges = np.ptp(x, axis=0)
    out = np.full(x.shape[1], np.nan)
    crit = stats.f.ppf(1 - alpha, 1, df_residual)
    for j in range(x.shape[1]):
        if ranges[j] > 0:
            lam = (signal_to_noise / ranges[j]) ** 2 / minv[j, j]
            out[j] = float(stats.ncf.sf(crit, 1, df_residual, lam))
    return out


def evaluate(plan, model="quadratic", samples: int = 4000, seed: int = 0,
             signal_to_noise: float = 2.0) -> DesignEvaluation:
    """Evaluate ``plan`` (a ``doe.plan.Plan``) for ``model`` (name or term list).

    ``signal_to_noise`` (signal / sigma) sets the effect size of the power column.
    """
    if any(f.categorical for f in plan.factors):
        raise UserError("evaluate works on numeric factors; this plan has categorical factor(s) "
                        + ", ".join(f.name for f in plan.factors if f.categorical))
    coded = np.asarray(plan.coded, dtype=float)
    n, k = coded.shape
    names = [f.name for f in plan.factors]
    all_terms = resolve_model(model, names)
    all_names = term_names(all_terms, names)
    xb, block_names = _block_columns(np.asarray(plan.block))
    x_terms = model_matrix(coded, all_terms)
    x_full = np.column_stack([x_terms[:, :1], xb, x_terms[:, 1:]])
    full_names = ["Intercept"] + block_names + all_names[1:]
    keep, aliased = _estimable(x_full, full_names)
    warnings = []
    if aliased:
        warnings.append("cannot estimate " + ", ".join(aliased) + " (aliased with earlier terms); "
                        "drop them from the model or add runs")
    kept_terms = [all_terms[j - 1 - len(block_names)] for j in keep if j > len(block_names)]
    kept_names = [full_names[j] for j in keep if j == 0 or j > len(block_names)]
    x = x_full[:, keep]
    p = x.shape[1]
    df_blocks = sum(1 for j in keep if 0 < j <= len(block_names))
    df_model = len(kept_names) - 1
    df_residual = n - p
    from doe.matrix import pure_error_groups

    groups = pure_error_groups(coded, list(plan.block) if len(block_names) else None)
    df_pure = int(n - len(np.unique(groups)))
    df_lof = df_residual - df_pure
    if df_residual <= 0:
        warnings.append(f"no residual degrees of freedom ({n} runs for {p} coefficients): "
                        "add runs to test the model")
    xtx = x.T @ x
    minv = np.linalg.inv(xtx)
    lev = np.einsum("ij,jk,ik->i", x, minv, x)
    high = [i + 1 for i, h in enumerate(lev) if h > 2 * p / n and h < 1 - 1e-9]
    if np.any(lev > 1 - 1e-9):
        warnings.append("run(s) " + ", ".join(str(i + 1) for i in np.flatnonzero(lev > 1 - 1e-9))
                        + " have leverage 1: the model passes exactly through them")
    # VIF over the model terms (blocks kept in the regression, as Design-Expert does)
    cols = x[:, 1:] - x[:, 1:].mean(axis=0)
    norms = np.linalg.norm(cols, axis=0)
    corr = (cols.T @ cols) / np.outer(norms, norms)
    vif_all = np.diag(np.linalg.inv(corr)) if corr.size else np.array([])
    col_names = [full_names[j] for j in keep[1:]]
    vif = {nm: float(v) for nm, v in zip(col_names, vif_all) if not nm.startswith("Block ")}
    se_all = np.sqrt(np.diag(minv))
    std_error = {nm: float(v) for nm, v in zip([full_names[j] for j in keep], se_all) if not nm.startswith("Block ")}
    power_all = term_power(x, minv, df_residual, signal_to_noise)
    power = {nm: float(v) for nm, v in zip([full_names[j] for j in keep], power_all)
             if nm != "Intercept" and not nm.startswith("Block ")}
    bad_vif = [t for t, v in vif.items() if v > 10]
    if bad_vif:
        warnings.append("VIF above 10 (terms badly correlated): " + ", ".join(bad_vif))
    d_eff = float(np.exp(np.linalg.slogdet(xtx)[1] / p) / n)
    # Prediction variance: blocks at their average (centred columns are zero there)
    def spv(points):
        points = np.atleast_2d(points)
        f = model_matrix(points, kept_terms)
        f = np.column_stack([f[:, :1], np.zeros((len(points), df_blocks)), f[:, 1:]])
        return n * np.einsum("ij,jk,ik->i", f, minv, f)

    rng = np.random.default_rng(seed)
    centre = float(spv(np.zeros(k))[0])
    unit = np.vstack([_directions(rng, samples, k), np.eye(k), -np.eye(k)])
    s1 = spv(unit)
    corners = np.array(list(itertools.product([-1.0, 1.0], repeat=k))) if k <= 12 else \
        np.sign(rng.standard_normal((samples, k)))
    sc = spv(corners)
    radius = float(np.linalg.norm(coded, axis=1).max())
    cube = np.abs(coded).max() <= 1 + 1e-9
    if cube:
        region = "cube"
        pts = rng.uniform(-1, 1, (samples, k))
    else:
        region = f"sphere r={radius:.4g}"
        dirs = _directions(rng, samples, k)
        pts = dirs * radius * rng.random((samples, 1)) ** (1.0 / k)
    v = np.sort(spv(pts))
    fds = {fr: float(np.quantile(v, fr)) for fr in FDS_FRACTIONS}
    spread = 0.0
    for r in sorted({0.5, 1.0, max(radius, 1e-9)}):
        vals = spv(r * _directions(rng, 500, k))
        spread = max(spread, float((vals.max() - vals.min()) / max(vals.mean(), 1e-300)))
    rotatable = spread < 1e-6
    off = np.abs(corr - np.eye(len(corr))) if corr.size else np.zeros((0, 0))
    is_block = np.array([nm.startswith("Block ") for nm in col_names], dtype=bool)
    if off.size:  # block columns are a coding of one factor: their mutual correlation is no design flaw
        off[np.ix_(is_block, is_block)] = 0.0
    pairs = []
    for i, j in itertools.combinations(range(len(col_names)), 2):
        if off[i, j] > 1e-8:
            pairs.append((col_names[i], col_names[j], float(corr[i, j])))
    pairs.sort(key=lambda t: -abs(t[2]))
    max_corr = float(off.max()) if off.size else 0.0
    if high:
        warnings.append("high leverage (> 2p/N) at run(s) " + ", ".join(map(str, high)))
    return DesignEvaluation(
        runs=n, model=str(model) if isinstance(model, str) else ",".join(model), terms=tuple(kept_names),
        aliased=aliased, df_model=df_model, df_blocks=df_blocks, df_residual=df_residual,
        df_lack_of_fit=int(df_lof), df_pure_error=df_pure, vif=vif, std_error=std_error, power=power,
        signal_to_noise=float(signal_to_noise), leverage=tuple(float(h) for h in lev),
        d_efficiency=d_eff, spv_center=centre,
        spv_radius1={"min": float(s1.min()), "mean": float(s1.mean()), "max": float(s1.max())},
        spv_corners={"min": float(sc.min()), "mean": float(sc.mean()), "max": float(sc.max())},
        fds=fds, fds_region=region, rotatable=bool(rotatable), rotatability_spread=spread,
        orthogonal=bool(max_corr < 1e-8), max_correlation=max_corr, correlated_pairs=tuple(pairs),
        warnings=tuple(warnings),
        leverage_run_order=tuple(float(lev[i]) for i in np.argsort(np.asarray(plan.run_order), kind="stable")))
