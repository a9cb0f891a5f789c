"""The quick winnower study end to end: the plan is seed 003's Table 4, every response
follows the seed's equation 10 from the counts, and the analysis, optimum and report
are written."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from experiments.pipeline import run_study
from experiments.study import load_study

ROOT = Path(__file__).resolve().parents[1]


def test_quick_winnower_study_end_to_end(tmp_path):
    main = load_study(ROOT / "experiments" / "studies" / "winnower_bbd.toml")
    # the main job as shipped: the source's means of three repetitions (its section 2.5)
    assert main.repetitions == 3 and main.fixed["model"] == "dilute"
    study = load_study(ROOT / "experiments" / "studies" / "winnower_bbd_quick.toml")
    assert study.repetitions == 3  # as shipped; one run per point here keeps CI in its budget
    assert study.fixed["model"] == main.fixed["model"]
    study = replace(study, repetitions=1)  # (repetitions: tests/test_reliability_study.py)
    result = run_study(study, runs_root=tmp_path, workers=2, progress=False)
    assert result.summary.done == 27 and result.summary.failed == 0
    results = pd.read_csv(result.results_csv)
    # the 27 settings are those of seed 003_ca625a8f385a6e5b.txt Table 4 (published)
    table4 = pd.read_csv(ROOT / "experiments" / "data" / "winnower_table4.csv")
    cols = ["width", "air_speed", "h_dist", "v_dist"]

    def key(df):
        return sorted(map(tuple, df[cols].to_numpy(dtype=float).round(9)))

    assert key(results) == key(table4)
    # equation 10: R_L = N1 / N2 x 100, unfilled grains in outlet 2 over all unfilled collected
    n1, n2 = results["unfilled_outlet2"], results["unfilled_outlet1"] + results["unfilled_outlet2"]
    np.testing.assert_allclose(results["removal_rate"], 100 * n1 / n2, rtol=1e-12)
    assert results["seed"].nunique() == 27
    analysis = json.loads((result.outdir / "analysis_removal_rate.json").read_text())
    anova = {row["source"]: row for row in analysis["anova"]}
    y = results["removal_rate"].to_numpy()
    assert abs(anova["Cor Total"]["ss"] - ((y - y.mean()) ** 2).sum()) < 1e-8
    assert anova["Cor Total"]["df"] == 26
    optimum = json.loads((result.outdir / "optimum.json").read_text())
    assert set(optimum["factors"]) == set(cols)
    for f in study.factors:  # inside the coded cube of the Box-Behnken design
        assert f.factor.low - 1e-9 <= optimum["factors"][f.name] <= f.factor.high + 1e-9
    pictures = list(result.outdir.glob("device_run*.png"))  # one centre-point run, drawn again
    assert len(pictures) == 1 and pictures[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    run_id = int(pictures[0].name.split("_")[1].removeprefix("run"))
    assert results.loc[results["run_order"] == run_id, "point_type"].item() == "center"
    html = (result.outdir / "report" / "report.html").read_text()
    assert "removal_rate" in html and "<img" in html
