"""A study from file to report: plan, runs, results.csv, analysis, optimum, report.

Stages talk through files in ``runs/<study>/``: ``plan.csv`` (the plan), the ledger
``ledger.sqlite`` (the one truth: every command that analyses the study reads it),
``results.csv`` (an export rebuilt from the ledger: plan plus responses, importable in
Design-Expert or Minitab), ``analysis_<response>.json`` / ``.txt``, ``optimum.json``
(the best solution with each response's prediction intervals and the hash of the runs
it came from), ``confirm.json`` and the report in ``report/``. ``doe confirm`` reads
``optimum.json`` and refuses it when it is stale.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import pandas as pd

from doe.coding import coded_name
from doe.errors import UserError
from doe.files import write_atomic as _write_atomic
from doe.jsonable import records
from experiments.ledger import Ledger, check_marker, write_marker
from experiments.runner import RunSpec, RunSummary, check_executor, execute, run_seed
from experiments.study import MAX_RUNS, Study, load_study

RESULTS_CSV = "results.csv"
LEDGER_FILE = "ledger.sqlite"
OPTIMUM_JSON = "optimum.json"
CONFIRM_JSON = "confirm.json"


@dataclass(frozen=True)
class StudyRun:
    """What ``doe run`` did: the run summary (None for measured data), files and notes."""

    study: str
    outdir: Path
    summary: RunSummary | None
    results_csv: Path | None
    files: tuple = ()
    notes: tuple = ()

    def to_dict(self) -> dict:
        return {"study": self.study, "outdir": str(self.outdir),
                "summary": None if self.summary is None else self.summary.to_dict(),
                "results_csv": None if self.results_csv is None else str(self.results_csv),
                "files": [str(f) for f in self.files], "notes": list(self.notes)}


# -- files ------------------------------------------------------------------------
def write_atomic(path: Path, text: str) -> Path:
    """Write a study output all or nothing (``doe.files.write_atomic``, folders made)."""
    return _write_atomic(path, text, make_parents=True)


def write_json(path: Path, obj) -> Path:
    return write_atomic(path, json.dumps(obj, indent=2, allow_nan=False, default=_plain) + "\n")


def _plain(value):
    if hasattr(value, "item"):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def read_json(path: Path, what: str, remedy: str) -> dict:
    """A JSON output of the study; damage is one line naming the file and the way out."""
    try:
        obj = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UserError(f"{path} does not exist: {remedy}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserError(f"{path}: the {what} is damaged ({type(exc).__name__}); {remedy}") from None
    if not isinstance(obj, dict):
        raise UserError(f"{path}: the {what} is damaged (not a JSON object); {remedy}")
    return obj


def output_dir(study: Study, runs_root="runs", quick: bool = False) -> Path:
    """``runs/<study>/``; with ``quick``, the folder of the study's quick variant."""
    return Path(runs_root) / (quick_variant(study).name if quick else study.name)


def quick_variant(study: Study) -> Study:
    """The study ``--quick`` runs: its quick twin file, or else its quick preset.

    The twin is ``<stem>_quick.toml`` beside the study file (``winnower_bbd_quick.toml``
    for ``winnower_bbd.toml``): ``doe run X.toml --quick`` and ``doe run X_quick.toml``
    are then one study in one folder, ``runs/<twin name>/``. Without a twin file, the
    study with ``preset = "quick"`` under the name ``<study>_quick``. A twin (a name
    ending in ``_quick``) is its own quick variant.
    """
    if study.name.endswith("_quick"):
        return study
    twin = study.path.with_name(study.path.stem + "_quick.toml")
    if twin.is_file():
        allow = () if study.device_target is None else (study.device_target.partition(":")[0],)
        other = load_study(twin, allow_modules=allow, import_device=study.device_target is not None)
        if other.device != study.device or other.data != study.data:
            raise UserError(f"--quick: the quick twin {twin} has another device than {study.path}; "
                            "run the twin itself, or rename it")
        return other
    return replace(study, name=study.name + "_quick", fixed={**study.fixed, "preset": "quick"})


# -- plan and runs ------------------------------------------------------------------
def make_plan_frame(study: Study, max_runs: int | None = None) -> pd.DataFrame:
    """The study's plan as ``doe.plan.make_plan`` makes it (or read from its plan file)."""
    if study.design == "file":
        return read_plan_file(study)
    try:
        from doe.plan import MAX_PLAN_RUNS, make_plan
    except ImportError as exc:  # pragma: no cover - doe.plan is part of the toolkit
        raise UserError(f"plans are not available in this install ({exc})") from None
    if study.design is None:
        raise UserError(f"{study.path}: a measured-data study has no plan to make")
    options = dict(study.design_options)
    center = options.pop("center", None)
    try:
        plan = make_plan(study.design, study.doe_factors, center=center,
                         replicates=study.replicates, seed=study.seed,
                         max_runs=MAX_PLAN_RUNS if max_runs is None else max_runs, **options)
    except UserError as exc:  # say which file the bad option came from
        raise UserError(f"{study.path}: [design]: {exc}") from None
    return plan.to_frame()


def read_plan_file(study: Study) -> pd.DataFrame:
    """A plan CSV with an actual-value column per factor; run and coded columns are added.

    Missing ``std_order``/``run_order`` become 1..n in file order, a missing ``block``
    1, a missing ``point_type`` empty; coded columns are (re)computed from the factors.
    """
    path = study.design_options["plan"]
    try:
        frame = pd.read_csv(path)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise UserError(f"{study.path}: plan file {path} cannot be read as CSV ({exc})") from None
    if frame.empty:
        raise UserError(f"{study.path}: plan file {path} has no runs")
    for sf in study.factors:
        if sf.name not in frame.columns:
            raise UserError(f"plan file {path}: no column {sf.name!r} for factor {sf.name} "
                            f"(its columns: {', '.join(map(str, frame.columns))})")
        values = pd.to_numeric(frame[sf.name], errors="coerce")
        if not sf.factor.categorical and values.isna().any():
            i = int(values.isna().to_numpy().nonzero()[0][0])
            raise UserError(f"plan file {path}: row {i + 1}, column {sf.name}: "
                            f"{frame[sf.name].iloc[i]!r} is not a number")
    n = len(frame)
    head = pd.DataFrame({
        "std_order": frame["std_order"] if "std_order" in frame else range(1, n + 1),
        "run_order": frame["run_order"] if "run_order" in frame else range(1, n + 1),
        "block": frame["block"] if "block" in frame else 1,
        "point_type": frame["point_type"] if "point_type" in frame else "",
    })
    for sf in study.factors:
        head[sf.name] = frame[sf.name] if sf.factor.categorical else frame[sf.name].astype(float)
    for sf in study.factors:
        if not sf.factor.categorical:
            head[coded_name(sf.name)] = sf.factor.to_coded(head[sf.name].to_numpy())
    return head


def run_ids(frame: pd.DataFrame) -> list[int]:
    """A run's id in the ledger is its run order (1..n) in the seeded plan."""
    order = frame["run_order"].astype(int).tolist() if "run_order" in frame else []
    if len(set(order)) == len(frame):
        return order
    return list(range(1, len(frame) + 1))


def run_id_of(point_id: int, repetition: int, repetitions: int) -> int:
    """Ledger id of repetition ``repetition`` (1..N) of design point ``point_id`` (its run order)."""
    return (point_id - 1) * repetitions + repetition


def _device(study: Study) -> str:
    """The device a simulated study runs (the callers refuse measured-data studies first)."""
    if study.device is None:
        raise UserError(f"{study.path}: a measured-data study has no device to run")
    return study.device


def plan_specs(study: Study, frame: pd.DataFrame, preset: str | None = None) -> list[RunSpec]:
    """One RunSpec per plan row and repetition: fixed parameters plus the factors' actual values.

    With ``repetitions = N`` design point ``i`` (its run order) is run N times, as ledger
    runs ``(i - 1) N + 1 .. i N``, each with its own seed from the study seed.
    """
    specs = []
    n = study.repetitions
    for point_id, (_, row) in zip(run_ids(frame), frame.iterrows()):
        actual = {sf.name: row[sf.name] for sf in study.factors}
        params = study.device_params(actual, preset)
        for rep in range(1, n + 1):
            run_id = run_id_of(point_id, rep, n)
            specs.append(RunSpec(run_id=run_id, device=_device(study), params=params,
                                 seed=run_seed(study.seed, run_id), target=study.device_target))
    return sorted(specs, key=lambda s: s.run_id)


def results_frame(study: Study, frame: pd.DataFrame, runs: Sequence) -> pd.DataFrame:
    """The plan in run order with each point's seed and responses (blank where it failed).

    ``runs`` are the ledger's plan runs. The study's responses come first, then any other
    outputs the device returned (e.g. the counts behind a rate), in the order the device
    gave them. With ``repetitions = N`` a point's responses are the mean of its finished
    repetitions, with ``<response>_sd`` (their standard deviation, n - 1) and
    ``repetitions`` (how many finished); its seeds are listed in ``seeds``.
    """
    out = frame.copy()
    out.insert(0, "_run_id", run_ids(frame))
    by_id = {r.run_id: r for r in runs}
    n = study.repetitions
    extra: list[str] = []
    for r in by_id.values():
        for key in (r.responses or {}):
            if key not in study.response_names and key not in extra:
                extra.append(key)
    names = study.response_names + extra
    columns: dict[str, list] = {name: [] for name in names}
    sds: dict[str, list] = {name: [] for name in study.response_names}
    seeds, counts = [], []
    for point in out["_run_id"]:
        reps = [by_id.get(run_id_of(point, k, n)) for k in range(1, n + 1)]
        done = [r for r in reps if r is not None and r.status == "done"]
        seeds.append(" ".join(str(r.seed) for r in reps if r is not None))
        counts.append(len(done))
        for name in names:
            given = [(r.responses or {}).get(name) for r in done]
            values = [float(v) for v in given if v is not None]
            columns[name].append(sum(values) / len(values) if values else math.nan)
            if name in sds:
                sds[name].append(float(pd.Series(values).std(ddof=1)) if len(values) > 1 else math.nan)
    if n == 1:
        out["seed"] = [int(s) if s else None for s in seeds]
        out["seed"] = out["seed"].astype("Int64")
        for name in names:
            out[name] = columns[name]
    else:
        out["seeds"] = seeds
        out["repetitions"] = counts
        for name in names:
            out[name] = columns[name]
            if name in sds:
                out[f"{name}_sd"] = sds[name]
    return out.sort_values("_run_id").drop(columns="_run_id").reset_index(drop=True)


def write_results(results: pd.DataFrame, outdir: Path) -> Path:
    return write_atomic(outdir / RESULTS_CSV, results.to_csv(index=False))


def results_hash(study: Study, results: pd.DataFrame) -> str:
    """What an optimum depends on: the study's analysis keys and the analysed runs."""
    text = study.analysis_hash() + "\n" + results.to_csv(index=False)
    return hashlib.sha256(text.encode()).hexdigest()


def _check_size(study: Study, frame: pd.DataFrame, max_runs: int | None) -> None:
    limit = MAX_RUNS if max_runs is None else max_runs
    total = len(frame) * study.repetitions
    if total > limit:
        raise UserError(f"{study.path}: the plan has {total} runs, more than the limit of {limit}; "
                        "check [design] and replicates/repetitions, or raise the limit with --max-runs N")


# -- the study ----------------------------------------------------------------------
def run_study(study: Study, *, runs_root="runs", quick: bool = False, workers: int | None = None,
              threads: int | None = None, scheduler: str | None = None,
              dask_local: int | None = None, timeout: float | None = None,
              retry_failed: bool = False, progress: bool = True, analyse: bool = True,
              allow_incomplete: bool = False, redefine: bool = False,
              max_runs: int | None = None) -> StudyRun:
    """Everything ``doe run`` does: plan, runs (resumable), results.csv, analysis, report.

    The ledger is the one truth: results.csv is rebuilt from it after the runs. A
    study whose runs are not all done is not analysed unless ``allow_incomplete``.
    """
    notes: list[str] = []
    if quick:
        given, study = study, quick_variant(study)
        if study.path != given.path:
            notes.append(f"--quick: ran the quick twin {study.path}")
    outdir = output_dir(study, runs_root)
    timeout = timeout if timeout is not None else study.timeout
    if not study.simulated:
        return _run_measured(study, outdir, analyse, redefine)
    check_executor(workers, threads, scheduler, dask_local, timeout)  # refused before any write
    if study.device_target is None:
        raise UserError(f"{study.path}: the device was not checked (load_study(import_device=True))")
    frame = make_plan_frame(study, max_runs)
    _check_size(study, frame, max_runs)
    specs = plan_specs(study, frame)
    ledger_path = outdir / LEDGER_FILE
    check_marker(outdir, ledger_path)
    outdir.mkdir(parents=True, exist_ok=True)
    with Ledger(ledger_path) as ledger:
        ledger.acquire()
        ledger.claim(study.name, study.definition(), study.definition_hash(), str(study.path),
                     redefine=redefine)
        ledger.set_meta(study=study.to_dict(), quick=quick, plan_runs=len(specs),
                        repetitions=study.repetitions)
        ledger.sync_plan([(s.run_id, s.inputs(), s.seed) for s in specs])
        write_marker(outdir, ledger)
        write_atomic(outdir / "plan.csv", frame.to_csv(index=False))
        try:
            summary = execute(study.name, specs, ledger, workers=workers, threads=threads,
                              scheduler=scheduler, dask_local=dask_local, timeout=timeout,
                              retry_failed=retry_failed, progress=progress,
                              required=study.response_names)
        finally:
            write_marker(outdir, ledger)
        runs = ledger.runs()
    results = results_frame(study, frame, runs)
    results_csv = write_results(results, outdir)
    files: list[Path] = []
    if summary.failed:
        notes.append(f"{summary.failed} runs failed (see doe status); rerun with --retry-failed "
                     "after fixing the cause")
    if analyse:
        complete = _complete_points(study, results)
        if len(complete) < len(results) and not allow_incomplete:
            notes.append(f"not analysed: {len(results) - len(complete)} of {len(results)} design "
                         "points have no result; fix the cause and `doe run --retry-failed`, or "
                         "analyse the finished ones with --allow-incomplete")
        elif len(complete) == 0:
            notes.append("not analysed: no design point has a result")
        else:
            if len(complete) < len(results):
                notes.append(f"the analysis uses the {len(complete)} of {len(results)} design "
                             "points that finished (--allow-incomplete)")
            picture = _device_picture(study, frame, specs, outdir, notes)
            files = _analyse_into(study, complete, outdir, notes, run_times=_run_times(runs),
                                  device_picture=picture)
    return StudyRun(study.name, outdir, summary, results_csv, tuple(files), tuple(notes))


def _complete_points(study: Study, results: pd.DataFrame) -> pd.DataFrame:
    done = results.dropna(subset=study.response_names)
    if study.repetitions > 1:
        done = done[done["repetitions"] == study.repetitions]
    return done.reset_index(drop=True)


def _run_times(runs) -> dict:
    return {r.run_id: r.elapsed_s for r in runs if r.status == "done"}


def _run_measured(study: Study, outdir: Path, analyse: bool, redefine: bool) -> StudyRun:
    """A measured-data study: its rows become the ledger's done runs, then the analysis."""
    data = _read_data(study)
    ledger_path = outdir / LEDGER_FILE
    check_marker(outdir, ledger_path)
    outdir.mkdir(parents=True, exist_ok=True)
    rows = records(data)
    with Ledger(ledger_path) as ledger:
        ledger.acquire()
        ledger.claim(study.name, study.definition(), study.definition_hash(), str(study.path),
                     redefine=redefine)
        ledger.set_meta(study=study.to_dict(), quick=False, plan_runs=len(rows), measured=True)
        ledger.sync_plan([(i, {"data": str(study.data), "row": row}, 0)
                          for i, row in enumerate(rows, start=1)])
        for run in ledger.runs(status="pending"):
            row = rows[run.run_id - 1]
            ledger.finish(run.run_id, responses={r: row.get(r) for r in study.response_names},
                          error=None, elapsed_s=0.0)
        write_marker(outdir, ledger)
    results_csv = write_results(data, outdir)
    notes: list[str] = []
    files = _analyse_into(study, data, outdir, notes) if analyse else []
    return StudyRun(study.name, outdir, None, results_csv, tuple(files), tuple(notes))


def study_results(study: Study, runs_root="runs", quick: bool = False, *,
                  allow_incomplete: bool = False) -> tuple[pd.DataFrame, dict, Path | None]:
    """The analysed runs of a finished study, from its ledger (the one truth).

    Returns ``(results, run_times, device_picture)``. Refused: a study never run, a
    ledger of another definition (the study file changed since), a lost ledger, and
    a study with design points that have no result unless ``allow_incomplete``.
    """
    if quick:
        study = quick_variant(study)
    outdir = output_dir(study, runs_root)
    ledger_path = outdir / LEDGER_FILE
    check_marker(outdir, ledger_path)
    again = f"`doe run {study.path}{' --quick' if quick else ''}`"
    if not ledger_path.is_file():
        raise UserError(f"study {study.name} has not been run yet (no {ledger_path}): {again}")
    with Ledger(ledger_path) as ledger:
        meta = ledger.meta()
        runs = ledger.runs()
    if meta.get("definition_hash") not in (None, study.definition_hash()):  # None: an older ledger
        raise UserError(f"{ledger_path} holds the runs of another definition of study {study.name} "
                        f"(the study file changed since): {again} first")
    if not study.simulated:
        data = pd.DataFrame([r.inputs.get("row", {}) for r in runs])
        return data, {}, None
    frame = make_plan_frame(study)
    results = results_frame(study, frame, runs)
    complete = _complete_points(study, results)
    if len(complete) < len(results) and not allow_incomplete:
        raise UserError(f"study {study.name}: {len(results) - len(complete)} of {len(results)} design "
                        f"points have no result (see doe status): {again} to finish it, or give "
                        "--allow-incomplete to use the finished ones")
    if complete.empty:
        raise UserError(f"study {study.name}: no design point has a result (see doe status)")
    pictures = sorted(outdir.glob("device_run*.png"), key=lambda p: p.stat().st_mtime, reverse=True)
    return complete, _run_times(runs), (pictures[0] if pictures else None)


def _device_picture(study: Study, frame: pd.DataFrame, specs: Sequence[RunSpec], outdir: Path,
                    notes: list) -> Path | None:
    """A picture of one run (the first centre point, else run 1) for the report, drawn once."""
    from experiments.devices import render_run_png

    ids = run_ids(frame)
    centre = [i for i, kind in zip(ids, frame.get("point_type", [""] * len(ids))) if kind == "center"]
    first = run_id_of(centre[0] if centre else min(ids), 1, study.repetitions)
    spec = next(s for s in specs if s.run_id == first)
    path = outdir / f"device_run{spec.run_id}_{spec.input_hash[:8]}.png"
    if path.is_file():
        return path
    try:
        drawn = render_run_png(spec.target or spec.device, spec.params, spec.seed, path)
    except Exception as exc:  # the picture is an extra: the study goes on without it
        notes.append(f"no device picture: {type(exc).__name__}: {exc}")
        return None
    return None if drawn is None else Path(drawn)


def _read_data(study: Study) -> pd.DataFrame:
    from doe.data import read_table

    try:
        data = read_table(str(study.data))
    except UserError as exc:
        raise UserError(f"{study.path}: {exc}") from None
    for name in [f.name for f in study.factors] + study.response_names:
        if name not in data.columns:
            raise UserError(f"{study.path}: data file {study.data} has no column {name!r} "
                            f"(its columns: {', '.join(map(str, data.columns))})")
    return data


# -- analysis, optimum, report -------------------------------------------------------
def _analyse_into(study: Study, results: pd.DataFrame, outdir: Path, notes: list, *,
                  confirmation: pd.DataFrame | None = None,
                  run_times: Mapping[int, float] | None = None,
                  device_picture: Path | None = None) -> list[Path]:
    """Analysis per response, the optimum with the study's goals, and the report."""
    from experiments import analysis_bridge as bridge

    files: list[Path] = []
    analyses = {}
    for response in study.responses:
        values = pd.to_numeric(results[response.name], errors="coerce").dropna()
        if len(values) and values.nunique() == 1:
            notes.append(f"response {response.name} does not vary (every run gave {values.iloc[0]:g}): "
                         "nothing to analyse; check the device's preset and ranges")
            continue
        try:
            analysis = bridge.analyze(study, results, response.name)
            _check_finite_analysis(bridge, analysis, response.name)
        except UserError as exc:
            notes.append(f"analysis of {response.name} failed: {exc}")
            continue
        analyses[response.name] = analysis
        for warning in getattr(analysis, "warnings", ()):
            notes.append(f"{response.name}: {warning}")
        files.append(write_json(outdir / f"analysis_{response.name}.json", bridge.analysis_dict(analysis)))
        files.append(write_atomic(outdir / f"analysis_{response.name}.txt", bridge.analysis_text(analysis)))
    optimization = None
    if any(r.goal != "none" for r in study.responses) and len(analyses) == len(study.responses):
        try:
            optimization, optimum = bridge.optimize(study, results, analyses)
            # doe confirm refuses an optimum whose inputs are not the ledger's runs of today
            optimum["inputs_hash"] = results_hash(study, results)
            files.append(write_json(outdir / OPTIMUM_JSON, optimum))
            notes.extend(f"optimum: {w}" for w in optimum["warnings"] + optimum["headline"])
            previous = outdir / CONFIRM_JSON
            if confirmation is None and previous.is_file():  # keep a confirmation of this optimum
                try:
                    confirmed = read_json(previous, "confirmation", "doe confirm writes it again")
                    if confirmed.get("optimum_hash") == optimum["inputs_hash"]:
                        confirmation = confirmation_frame(confirmed)
                except UserError as exc:
                    notes.append(f"confirmation left out: {exc}")
        except UserError as exc:
            notes.append(f"optimisation failed: {exc}")
    if analyses:
        try:
            times = None if run_times is None else pd.DataFrame(
                {"run": list(run_times), "seconds": list(run_times.values())})
            files.append(bridge.report(study, results, analyses, outdir, optimization=optimization,
                                       confirmation=confirmation, run_times=times,
                                       device_picture=device_picture))
        except ImportError as exc:
            notes.append(f"report skipped: {exc}")
        except UserError as exc:
            notes.append(f"report failed: {exc}")
        except Exception as exc:  # a bug in the report stage must not cost the study's results
            notes.append(f"report failed (a bug, please report it): {type(exc).__name__}: {exc}")
    return files


def _check_finite_analysis(bridge, analysis, response: str) -> None:
    """A fit with NaN or infinite coefficients is an error, never a saved model."""
    fit = bridge._fit_of(analysis)
    coef = getattr(fit, "coef", None)
    if coef is not None and not all(math.isfinite(float(c)) for c in coef):
        raise UserError(f"response {response}: the fit is not finite (responses too large, or the "
                        "transform overflows); rescale the response or choose another transform")


# -- confirmation ---------------------------------------------------------------------
def confirmation(optimum: Mapping, responses: Mapping[str, Sequence[float]]) -> dict:
    """Do confirmation runs fall inside the prediction intervals at the optimum?

    Per response: each run against the 95 % prediction interval of one new
    observation, and the mean of the n runs against the interval for a mean of n new
    observations, ``pred +- sqrt((h_pi^2 - h_ci^2) / n + h_ci^2)`` where ``h_pi`` and
    ``h_ci`` are the half widths of the single-observation prediction interval and of
    the confidence interval (both are ``t * sqrt(...)`` with the same t; Design-Expert's
    confirmation check).
    """
    out = {}
    for name, values in responses.items():
        pred = optimum["responses"][name]
        values = [float(v) for v in values]
        n = len(values)
        mean = sum(values) / n
        h_pi = 0.5 * (pred["pi_high"] - pred["pi_low"])
        h_ci = 0.5 * (pred["ci_high"] - pred["ci_low"])
        h_mean = math.sqrt(max(h_pi**2 - h_ci**2, 0.0) / n + h_ci**2)
        low, high = pred["pred"] - h_mean, pred["pred"] + h_mean
        out[name] = {
            "pred": pred["pred"], "runs": values, "mean": mean, "n": n,
            "pi_low": pred["pi_low"], "pi_high": pred["pi_high"],
            "runs_inside_pi": [pred["pi_low"] <= v <= pred["pi_high"] for v in values],
            "mean_pi_low": low, "mean_pi_high": high, "mean_inside": low <= mean <= high,
        }
    return out


def confirm_study(study: Study, *, n_runs: int = 3, runs_root="runs", quick: bool = False,
                  workers: int | None = None, threads: int | None = None,
                  scheduler: str | None = None, dask_local: int | None = None,
                  timeout: float | None = None, progress: bool = True,
                  allow_incomplete: bool = False) -> dict:
    """Simulate the predicted optimum with new seeds; write and return ``confirm.json``.

    The optimum must be the one the ledger's runs give today (its inputs' hash); the
    report is then rewritten whole, by the same path as ``doe run``, with the
    confirmation table.
    """
    if not study.simulated:
        raise UserError(f"{study.path}: a measured-data study has no device to confirm with; "
                        "confirm on the rig and add the runs to the data")
    if n_runs < 1:
        raise UserError(f"--runs {n_runs}: give 1 or more")
    if all(r.goal == "none" for r in study.responses):
        raise UserError(f"{study.path}: every response has goal = \"none\", so there is no optimum "
                        "to confirm; give a response a goal (max, min, target, range)")
    timeout = timeout if timeout is not None else study.timeout
    check_executor(workers, threads, scheduler, dask_local, timeout)
    results, run_times, picture = study_results(study, runs_root, quick,
                                                allow_incomplete=allow_incomplete)
    if quick:
        study = quick_variant(study)
    outdir = output_dir(study, runs_root)
    again = f"`doe run {study.path}{' --quick' if quick else ''}`"
    optimum = read_json(outdir / OPTIMUM_JSON, "optimum", f"{again} writes it again")
    if optimum.get("inputs_hash") != results_hash(study, results):
        raise UserError(f"{outdir / OPTIMUM_JSON} is stale: it was not computed from the ledger's "
                        f"runs of this study definition; {again} redoes the analysis and the optimum")
    try:
        actual = dict(optimum["factors"])
        predicted = {name: optimum["responses"][name] for name in study.response_names}
    except (KeyError, TypeError, ValueError):
        raise UserError(f"{outdir / OPTIMUM_JSON}: the optimum is damaged; {again} writes it "
                        "again") from None
    params = study.device_params(actual)
    specs = [RunSpec(run_id=i, device=_device(study), params=params, target=study.device_target,
                     seed=run_seed(study.seed, i, stream="confirm")) for i in range(1, n_runs + 1)]
    with Ledger(outdir / LEDGER_FILE) as ledger:
        ledger.acquire()
        ledger.claim(study.name, study.definition(), study.definition_hash(), str(study.path))
        summary = execute(study.name + " confirm", specs, ledger, workers=workers, threads=threads,
                          scheduler=scheduler, dask_local=dask_local,
                          timeout=timeout, retry_failed=True, progress=progress, kind="confirm",
                          required=study.response_names)
        rows = ledger.runs(kind="confirm", status="done")
    if not rows:
        raise UserError(f"every confirmation run failed: {summary.failures[0][1] if summary.failures else '?'}")
    values = {name: [r.responses[name] for r in rows] for name in study.response_names}
    result = {"study": study.name, "factors": actual, "seeds": [r.seed for r in rows],
              "runs": [r.run_id for r in rows], "failed": summary.failed,
              "failures": [{"run": r, "error": e} for r, e in summary.failures],
              "optimum_hash": optimum["inputs_hash"],
              "responses": confirmation({"responses": predicted}, values)}
    write_json(outdir / CONFIRM_JSON, result)
    notes: list[str] = []
    # the whole report again (analysis, optimum, Simulation section, run times), now with
    # the confirmation: the same call as doe run makes
    _analyse_into(study, results, outdir, notes, confirmation=confirmation_frame(result),
                  run_times=run_times, device_picture=picture)
    result["notes"] = notes
    return result


def confirmation_frame(result: Mapping) -> pd.DataFrame:
    """One row per confirmation run and response, then the mean against its interval."""
    rows = []
    for name, r in result["responses"].items():
        for i, (value, inside) in enumerate(zip(r["runs"], r["runs_inside_pi"]), start=1):
            rows.append({"response": name, "confirmation": f"run {i}", "seed": result["seeds"][i - 1],
                         "simulated": value, "predicted": r["pred"], "pi_low": r["pi_low"],
                         "pi_high": r["pi_high"], "inside": "yes" if inside else "no"})
        rows.append({"response": name, "confirmation": f"mean of {r['n']}", "seed": None,
                     "simulated": r["mean"], "predicted": r["pred"], "pi_low": r["mean_pi_low"],
                     "pi_high": r["mean_pi_high"], "inside": "yes" if r["mean_inside"] else "no"})
    return pd.DataFrame(rows)
