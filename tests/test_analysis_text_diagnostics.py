"""``doe analyze``'s text output lists the per-run diagnostics the README promises.

Checked against statsmodels (OLS of the full quadratic on the source's Table 4,
OLSInfluence), a second implementation."""

from pathlib import Path

import pandas as pd
import statsmodels.formula.api as smf
from statsmodels.stats.outliers_influence import OLSInfluence

from graindoe.cli import main

DATA = Path(__file__).resolve().parents[1] / "experiments" / "data" / "winnower_table4.csv"


def test_text_has_a_diagnostics_row_per_run(capsys):
    assert main(["analyze", str(DATA), "--response", "removal_rate"]) == 0
    text = capsys.readouterr().out
    block = text[text.index("Diagnostics per run"):].splitlines()[2:29]
    data = pd.read_csv(DATA)
    terms = ["width_coded", "air_speed_coded", "h_dist_coded", "v_dist_coded"]
    formula = ("removal_rate ~ (" + " + ".join(terms) + ")**2 + "
               + " + ".join(f"I({t}**2)" for t in terms))
    infl = OLSInfluence(smf.ols(formula, data).fit())
    for i, line in enumerate(block):
        cells = line.split()
        assert int(cells[0]) == data["run_order"][i]
        assert float(cells[4]) == round(infl.hat_matrix_diag[i], 3)
        assert abs(float(cells[6]) - infl.resid_studentized_external[i]) <= 5e-4
        assert abs(float(cells[7]) - infl.cooks_distance[0][i]) <= 5e-4


def test_table_format_of_the_diagnostics_equals_the_row_by_row_format():
    # the whole-table %-format against the slow obvious per-row f-string, on rows with
    # leverage 1 (NaN statistics print blank), outliers, negative zero and big values
    import numpy as np

    from doe.text import _diagnostics_row, diagnostics_lines

    rng = np.random.default_rng(4)
    m = 60
    d = pd.DataFrame({"run": list(range(1, m - 1)) + ["a", "12345"],
                      "actual": rng.normal(0, 1e4, m), "predicted": rng.normal(0, 1e-3, m),
                      "residual": rng.normal(0, 1, m), "leverage": rng.uniform(0, 1, m),
                      "studentized_internal": rng.normal(0, 2, m), "studentized_external": rng.normal(0, 2, m),
                      "cooks_d": rng.uniform(0, 3, m), "dffits": rng.normal(0, 1, m),
                      "outlier": rng.uniform(0, 1, m) < 0.2})
    d.loc[3, ["leverage", "residual"]] = [1.0, 0.0]
    d.loc[3, ["studentized_internal", "studentized_external", "cooks_d", "dffits"]] = np.nan
    d.loc[7, "dffits"] = np.inf
    d.loc[9, "residual"] = -0.0001
    expected = [_diagnostics_row(r[0], r[1:9], r[9]) for r in d.itertuples(index=False)]
    assert diagnostics_lines(d) == expected
    assert expected[3].split()[-1] == "1.000"  # blanks, not "nan", where leverage is 1


def test_json_in_pieces_equals_json_dumps_of_the_dict():
    # Analysis.json_chunks writes the per-run rows by a %-format; the slow obvious
    # version is json.dumps of the whole dict (records of every row)
    import json

    import numpy as np

    from doe.analysis import analyze
    from doe.coding import Factor
    from doe.diagnostics import diagnostics_json
    from doe.jsonable import records

    data = pd.read_csv(DATA)
    res = analyze(data, "removal_rate")
    assert "".join(res.json_chunks()) == json.dumps(res.to_dict(), allow_nan=False)
    # non-finite statistics (-> null), labels that are not integers, negative zero
    d = pd.DataFrame({"x": [-1.0, 0.0, 1.0, 2.0], "y": [1.0, 2.5, 2.0, 7.0]})
    fit = analyze(d, "y", [Factor("x", -1, 1)], model="x,x^2").fit
    diag = fit.diagnostics()
    diag["run"] = ["r1", "r2", 3, 4.5]
    diag.loc[0, "residual"] = -0.0
    diag.loc[1, "cooks_d"] = np.inf
    diag.loc[2, "dffits"] = np.nan
    text = "".join(diagnostics_json(diag, chunk=3))
    assert text == json.dumps(records(diag), allow_nan=False)
    assert "null" in text
