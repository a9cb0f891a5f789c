"""Fit summary (sequential model SS, lack of fit per order) and backward reduction.

Second methods: statsmodels ``anova_lm`` on nested OLS models; a slow reference
elimination written here with statsmodels type III tests.
"""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import statsmodels.formula.api as smf
from pyDOE3 import bbdesign
from statsmodels.stats.anova import anova_lm

from doe.analysis import analyze
from doe.coding import Factor
from doe.fitsummary import fit_summary
from doe.reduce import backward_eliminate, contains
from doe.terms import term_name

DATA = Path(__file__).resolve().parents[1] / "experiments" / "data" / "winnower_table4.csv"
FACTORS = [Factor("width", 20, 80, "mm"), Factor("air_speed", 5, 9, "m/s"),
           Factor("h_dist", 150, 250, "mm"), Factor("v_dist", 30, 90, "mm")]
C = [f"{f.name}_coded" for f in FACTORS]
LIN = " + ".join(C)
TWO = " + ".join(f"{a}:{b}" for i, a in enumerate(C) for b in C[i + 1:])
SQ = " + ".join(f"I({c}**2)" for c in C)


def test_sequential_ss_against_nested_anova_lm():
    d = pd.read_csv(DATA)
    fs = fit_summary(d, "removal_rate", FACTORS)
    m0 = smf.ols("removal_rate ~ 1", d).fit()
    m1 = smf.ols(f"removal_rate ~ {LIN}", d).fit()
    m2 = smf.ols(f"removal_rate ~ {LIN} + {TWO}", d).fit()
    m3 = smf.ols(f"removal_rate ~ {LIN} + {TWO} + {SQ}", d).fit()
    seq = fs.sequential.set_index("source")
    for label, small, big in [("Linear vs Mean", m0, m1), ("2FI vs Linear", m1, m2), ("Quadratic vs 2FI", m2, m3)]:
        ref = anova_lm(small, big).iloc[1]  # F uses the bigger model's residual, as Design-Expert
        assert seq.loc[label, "ss"] == pytest.approx(ref["ss_diff"], rel=1e-9)
        assert seq.loc[label, "df"] == ref["df_diff"]
        assert seq.loc[label, "f"] == pytest.approx(ref["F"], rel=1e-9)
        assert seq.loc[label, "p"] == pytest.approx(ref["Pr(>F)"], rel=1e-6)
    assert seq.loc["Mean vs Total", "ss"] == pytest.approx(27 * d.removal_rate.mean() ** 2)
    # a BBD cannot estimate the full cubic: Design-Expert marks it aliased
    assert bool(seq.loc["Cubic vs Quadratic", "aliased"])
    assert fs.suggested == "quadratic"
    # lack of fit per order = residual SS of that order minus pure error (3 centre runs)
    lof = fs.lack_of_fit.set_index("source")
    ss_pe = float(np.sum((d.removal_rate[[2, 19, 25]] - d.removal_rate[[2, 19, 25]].mean()) ** 2))
    for label, m in [("Linear", m1), ("2FI", m2), ("Quadratic", m3)]:
        assert lof.loc[label, "ss"] == pytest.approx(m.ssr - ss_pe, rel=1e-9)
        assert lof.loc[label, "df"] == m.df_resid - 2
    stats_ = fs.model_stats.set_index("source")
    assert stats_.loc["2FI", "adj_r2"] == pytest.approx(m2.rsquared_adj, rel=1e-9)


def _bbd_data(seed=11):
    x = bbdesign(3, center=3)
    rng = np.random.default_rng(seed)
    y = 20 + 3 * x[:, 0] - 2 * x[:, 1] + 0.4 * x[:, 2] + 1.5 * x[:, 0] * x[:, 1] + 2.5 * x[:, 0] ** 2 \
        + rng.normal(0, 0.5, len(x))
    return pd.DataFrame({"a": x[:, 0], "b": x[:, 1], "c": x[:, 2], "y": y})


def _reference_backward(d, alpha):
    """Slow obvious version with statsmodels: hierarchical backward elimination."""
    terms = ["a", "b", "c", "a:b", "a:c", "b:c", "I(a ** 2)", "I(b ** 2)", "I(c ** 2)"]
    parts = {"a": {"a"}, "b": {"b"}, "c": {"c"}, "a:b": {"a", "b"}, "a:c": {"a", "c"},
             "b:c": {"b", "c"}, "I(a ** 2)": {"a"}, "I(b ** 2)": {"b"}, "I(c ** 2)": {"c"}}
    removed = []
    while terms:
        m = smf.ols("y ~ " + " + ".join(terms), d).fit()
        p = anova_lm(m, typ=3)["PR(>F)"]
        # a main effect is protected while an interaction or square containing it remains
        free = [t for t in terms if not (len(parts[t]) == 1 and t in "abc"
                                          and any(u != t and parts[t] <= parts[u] for u in terms))]
        worst = max(free, key=lambda t: p[t])
        if p[worst] <= alpha:
            break
        removed.append((worst, float(p[worst])))
        terms.remove(worst)
    return removed, terms


def test_backward_elimination_against_reference():
    d = _bbd_data()
    fs = [Factor("a"), Factor("b"), Factor("c")]
    red = backward_eliminate(d, "y", fs, "quadratic", alpha_out=0.1)
    ref_removed, ref_terms = _reference_backward(d, 0.1)
    rename = {"I(a ** 2)": "a^2", "I(b ** 2)": "b^2", "I(c ** 2)": "c^2"}
    assert [t for t, _ in red.removed] == [rename.get(t, t) for t, _ in ref_removed]
    np.testing.assert_allclose([p for _, p in red.removed], [p for _, p in ref_removed], rtol=1e-6)
    assert red.fit.term_names[1:] == [rename.get(t, t) for t in ref_terms]
    assert red.fit.is_hierarchical()
    assert all(p > 0.1 for _, p in red.removed)


def test_reduction_keeps_hierarchy_of_significant_interaction():
    rng = np.random.default_rng(3)
    x = bbdesign(3, center=3)
    y = 10 + 4 * x[:, 0] * x[:, 1] + rng.normal(0, 0.2, len(x))  # b alone has no effect
    d = pd.DataFrame({"a": x[:, 0], "b": x[:, 1], "c": x[:, 2], "y": y})
    red = backward_eliminate(d, "y", [Factor("a"), Factor("b"), Factor("c")], "quadratic", alpha_out=0.05)
    kept = red.fit.term_names[1:]
    assert "a:b" in kept and "a" in kept and "b" in kept
    p = red.fit.anova().set_index("source")["p"]
    # every kept term above alpha-out is kept only because a kept term contains it
    weak = [t for t in red.fit.terms if p[term_name(t, ["a", "b", "c"])] > 0.05]
    assert weak, "this seed leaves a main effect that only hierarchy keeps"
    assert all(any(contains(u, t) for u in red.fit.terms) for t in weak)


def test_analyze_auto_and_reduce_report():
    d = pd.read_csv(DATA)
    res = analyze(d, "removal_rate", model="auto", reduce=True, alpha_out=0.1)
    # factors found from the plan's _coded columns, at Table 3's levels
    assert [(f.name, f.low, f.high) for f in res.fit.factors] == [
        ("width", 20, 80), ("air_speed", 5, 9), ("h_dist", 150, 250), ("v_dist", 30, 90)]
    assert len(res.fit.terms) == 14  # every quadratic term is significant (Table 5)
    assert res.reduction.empty
    assert res.fit_summary.set_index("source").loc["Quadratic", "suggested"]
    out = res.to_dict()
    assert out["fit_summary"][2]["source"] == "Quadratic"
    assert "model chosen by the fit summary: quadratic" in res.warnings


def test_order_fits_from_one_qr_equal_separate_least_squares():
    # the fit summary reads every order's fit from leading blocks of one QR (streamed in
    # chunks); here each order is fitted on its own with numpy's lstsq and its own QR
    from doe.fitsummary import fit_summary as fs_
    from doe.matrix import LeastSquares
    from doe.terms import MODEL_ORDERS, model_matrix, model_terms

    rng = np.random.default_rng(3)
    n, k = 230, 3
    x = rng.uniform(-1, 1, (n, k))
    x[:20] = x[20:40]  # replicates: pure error
    y = 5 + x @ [1.0, -2.0, 0.5] + 1.5 * x[:, 0] ** 2 - x[:, 1] * x[:, 2] + rng.normal(0, 0.3, n)
    block = np.repeat(["b1", "b2"], n // 2)
    y = y + (block == "b2") * 0.7
    X = model_matrix(x, model_terms("cubic", k))
    B = (block == "b1").astype(float) * 2 - 1  # sum-to-zero block column, after the intercept
    A = np.column_stack([X[:, :1], B, X[:, 1:], y])
    ls = LeastSquares.streamed(lambda s, e: A[s:e], n, A.shape[1] - 1, chunk=37)
    widths = [2 + len(model_terms(o, k)) for o in MODEL_ORDERS]
    nested = ls.nested_leverage_and_residuals(lambda s, e: A[s:e], widths, chunk=41)
    d = pd.DataFrame({"a": x[:, 0], "b": x[:, 1], "c": x[:, 2], "y": y, "blk": block})
    factors = [Factor("a", -1, 1), Factor("b", -1, 1), Factor("c", -1, 1)]
    stats_ = fs_(d, "y", factors, block="blk").model_stats.set_index("source")
    for order, w in zip(MODEL_ORDERS, widths):
        Xw = A[:, :w]
        beta = np.linalg.lstsq(Xw, y, rcond=None)[0]
        e = y - Xw @ beta
        h = np.sum(np.linalg.qr(Xw)[0] ** 2, axis=1)
        np.testing.assert_allclose(nested[w][0], h, rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(nested[w][1], e, rtol=1e-9, atol=1e-11)
        press = float(np.sum((e / (1 - h)) ** 2))
        label = {"mean": "Mean", "linear": "Linear", "2fi": "2FI", "quadratic": "Quadratic", "cubic": "Cubic"}[order]
        assert stats_.loc[label, "press"] == pytest.approx(press, rel=1e-10)


def test_pure_error_groups_equal_numpy_unique_rows():
    from doe.matrix import pure_error_groups

    rng = np.random.default_rng(8)
    x = rng.integers(-2, 3, (500, 3)) * 0.5
    x[::7, 1] = -0.0  # negative zero groups with zero
    blocks = rng.choice(["x", "y", "z"], 500)
    codes = np.unique(blocks, return_inverse=True)[1]
    ref = np.unique(np.column_stack([np.round(x, 9), codes]), axis=0, return_inverse=True)[1].ravel()
    np.testing.assert_array_equal(pure_error_groups(x, blocks), ref)
    ref = np.unique(np.round(x, 9), axis=0, return_inverse=True)[1].ravel()
    np.testing.assert_array_equal(pure_error_groups(x), ref)
