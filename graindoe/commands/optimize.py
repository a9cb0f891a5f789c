"""`doe optimize`, `predict`, `canonical`, `ridge`, `steepest`, `suggest`.

Thin layer over ``doe.optimize``: load the runs (``doe.data``), fit one model per
response (``doe.fit.fit_model``, or the GP of ``doe.optimize.gp``) or read a model
saved by ``doe analyze --save``, call the optimiser query, print text or ``--json``.
"""

from __future__ import annotations

import json
import sys
from typing import TYPE_CHECKING, Literal

from doe.errors import UserError
from graindoe.commands._options import choose_factors_cli
from graindoe.commands._tables import path_text

if TYPE_CHECKING:  # annotations only: the command imports what it runs lazily (`doe --help` stays fast)
    import numpy as np
    import pandas as pd

    from doe.fit import RSMFit, Surface
    from doe.optimize.gp import GPSurrogate

    _Model = Surface | RSMFit | GPSurrogate


# -- arguments --------------------------------------------------------------------------
def _model_options(p, default_model: str = "quadratic") -> None:
    p.add_argument("data", metavar="DATA",
                   help="runs table (.csv/.xlsx) or a model saved by doe analyze --save (.json)")
    p.add_argument("--factor", action="append", default=[], metavar="SPEC",
                   help="a factor NAME=LOW:HIGH[:UNIT] (as doe analyze), or a goal on a factor "
                        "NAME:GOAL[:LOW:HIGH] (e.g. air_speed:min to save fan power)")
    p.add_argument("--model", action="append", default=[], metavar="[RESPONSE=]MODEL",
                   help="auto, linear, 2fi, quadratic, cubic, a term list (A,B,A:B,A^2), or gp "
                        f"(default {default_model}); RESPONSE=MODEL gives one response its own model")
    p.set_defaults(default_model=default_model)
    p.add_argument("--block", metavar="COLUMN",
                   help="block column (default: the plan's 'block' column if it varies); effects averaged out")
    p.add_argument("--no-block", action="store_true", help="ignore any block column")
    p.add_argument("--reduce", action="store_true",
                   help="hierarchical backward elimination by p-value (as doe analyze)")
    p.add_argument("--alpha-out", type=float, default=0.1, help="p-value above which --reduce removes a term")
    p.add_argument("--transform", metavar="T", help="response transform as doe analyze (log10, sqrt, ...)")
    p.add_argument("--level", type=float, default=0.95, help="confidence level of the intervals (default 0.95)")
    p.add_argument("--seed", type=int, default=0, help="random seed (starts, GP restarts, suggestions); recorded")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _region_options(p) -> None:
    p.add_argument("--region", default="cube", choices=("cube", "sphere"),
                   help="coded cube (default) or the sphere of the axial radius")
    p.add_argument("--radius", type=float, help="sphere radius in coded units (default: the design's axial radius)")
    p.add_argument("--bound", action="append", default=[], metavar="NAME=LOW:HIGH",
                   help="narrow a factor's range (actual units)")
    p.add_argument("--constraint", action="append", default=[], metavar="EXPR",
                   help="linear constraint in actual units, e.g. '2*width + h_dist <= 300'")


def register(subparsers) -> None:
    p = subparsers.add_parser("optimize", help="numerical optimisation of one or more responses by desirability",
                              description="Maximise the overall Derringer-Suich desirability of the goals over "
                                          "the region, from the design points and seeded random starts.")
    _model_options(p)
    p.add_argument("--response", action="append", default=[], metavar="SPEC", required=True,
                   help="NAME:GOAL[:LOW:HIGH] or NAME:target:LOW:TARGET:HIGH, optionally "
                        ":weight=W:importance=I; goals max, min, target, range, none")
    _region_options(p)
    p.add_argument("--physical", action="append", default=[], metavar="NAME=LOW:HIGH",
                   help="physical bounds of a response, e.g. removal_rate=0:100 (warns when a prediction leaves them)")
    p.add_argument("--starts", type=int, default=40, help="random starts besides the design points (default 40)")
    p.add_argument("--solutions", type=int, default=5, help="distinct solutions to list (default 5)")
    p.add_argument("--overlay", metavar="X,Y", help="also write the feasible-region grid over factors X and Y")
    p.add_argument("--overlay-out", metavar="FILE.csv", help="where the overlay grid goes (default overlay.csv)")
    p.add_argument("--cv", metavar="loo|K", help="compare the quadratic with a GP by cross-validation")
    p.set_defaults(func=cmd_optimize)

    p = subparsers.add_parser("predict", help="prediction with confidence and prediction intervals at a setting")
    _model_options(p)
    p.add_argument("--response", required=True, metavar="NAME")
    p.add_argument("--at", required=True, metavar="NAME=V,...", help="factor settings in actual units")
    p.add_argument("--extrapolate", action="store_true", help="allow settings beyond the data's range")
    p.add_argument("--cv", metavar="loo|K", help="compare the quadratic with a GP by cross-validation")
    p.set_defaults(func=cmd_predict)

    p = subparsers.add_parser("canonical", help="stationary point and eigen-analysis of a second-order model")
    _model_options(p)
    p.add_argument("--response", required=True, metavar="NAME")
    p.add_argument("--threshold", type=float, help="eigenvalues below this count as zero "
                                                   "(default 0.1 x the largest, as R's rsm; 0 = exact)")
    _region_options(p)
    p.set_defaults(func=cmd_canonical)

    p = subparsers.add_parser("ridge", help="ridge analysis: constrained optima as the radius grows")
    _model_options(p)
    p.add_argument("--response", required=True, metavar="NAME")
    p.add_argument("--steps", type=int, default=10, help="radii from 0 to the region's edge (default 10 steps)")
    p.add_argument("--radii", metavar="R1,R2,...", help="explicit coded radii")
    p.add_argument("--descent", action="store_true", help="minimise instead of maximise")
    _region_options(p)
    p.set_defaults(func=cmd_ridge)

    p = subparsers.add_parser("steepest", help="path of steepest ascent/descent of a first-order model")
    _model_options(p, default_model="linear")
    p.add_argument("--response", required=True, metavar="NAME")
    p.add_argument("--dist", metavar="D1,D2,...", help="coded distances (default 0,0.5,...,5)")
    p.add_argument("--step", metavar="NAME=DELTA", help="step of one factor in actual units; others follow")
    p.add_argument("--steps", type=int, default=5, help="number of steps with --step (default 5)")
    p.add_argument("--descent", action="store_true", help="path of steepest descent")
    p.set_defaults(func=cmd_steepest)

    p = subparsers.add_parser("suggest", help="propose the next runs (expected improvement, or an axial block)")
    _model_options(p)
    p.add_argument("--response", action="append", default=[], metavar="SPEC", required=True)
    p.add_argument("--runs", type=int, default=4, help="runs to propose with --method ei (default 4)")
    p.add_argument("--method", default="ei", choices=("ei", "axial"))
    p.add_argument("--alpha", default="rotatable", help="axial distance for --method axial (default rotatable)")
    p.add_argument("--centers", type=int, default=2, help="centre points in the axial block (default 2)")
    p.add_argument("--out", required=True, metavar="PLAN.csv", help="plan file to write")
    _region_options(p)
    p.set_defaults(func=cmd_suggest)


# -- loading and fitting ----------------------------------------------------------------
class _Study:
    """The runs, factors and one fitted model per response."""

    def __init__(self, args, responses, model=None):
        import numpy as np

        from doe.analysis import analyze
        from doe.fit import code_data, load_model

        models_of = _model_choice(args, responses, model)
        specs = [s for s in args.factor if "=" in s and ":" not in s.partition("=")[0]]
        self.factor_goal_specs = [s for s in args.factor if s not in specs]
        self.data: pd.DataFrame | None = None
        self.design: np.ndarray | None = None
        self.observed: dict[str, tuple[float, float]] = {}
        self.notes: list[str] = []
        self.block: str | Literal[False] | None = None  # False: --no-block
        self.models: dict[str, _Model] = {}
        self.fits: dict[str, RSMFit] = {}
        self.lack_of_fit: set[str] = set()
        if str(args.data).lower().endswith(".json"):
            surface = load_model(args.data)
            if specs:
                raise UserError("--factor NAME=LOW:HIGH cannot re-code a saved model; drop it")
            for r in responses:
                if r != surface.response:
                    raise UserError(f"--response {r}: the model file {args.data} is for {surface.response!r}")
            self.factors = surface.factors
            self.models = {surface.response: surface}
            self.notes.append("model read from file: no runs, so no extrapolation check")
            return
        from doe.data import check_response, choose_factors, read_table

        df = read_table(args.data)
        for r in responses:
            check_response(df, r)
        self.block = False if getattr(args, "no_block", False) else args.block
        if self.block is None and "block" in df.columns and df["block"].nunique() > 1:
            self.block = "block"
        if specs:
            choice = choose_factors_cli(df, responses, specs, args.command, announce=False,
                                        exclude=[self.block] if self.block else [])
        else:
            choice = choose_factors(df, responses, exclude=[self.block] if self.block else [])
        self.factors = choice.factors
        self.notes += list(choice.warnings)
        self.data = df
        self.design = code_data(df, self.factors)
        for r in responses:
            y = check_response(df, r)
            self.observed[r] = (float(np.min(y)), float(np.max(y)))
            model = models_of[r]
            if model == "none":  # the runs are wanted, not a model (suggest --method axial)
                continue
            if str(model).strip().lower() == "gp":
                from doe.optimize.gp import fit_gp

                self.models[r] = fit_gp(df, r, self.factors, seed=args.seed)
            else:
                # the same analysis as `doe analyze` (model auto, --reduce, default blocks)
                result = analyze(df, r, list(self.factors), model=model, block=self.block,
                                 reduce=args.reduce, alpha_out=args.alpha_out, transform=args.transform)
                fit = result.fit
                self.models[r] = self.fits[r] = fit
                self.notes += [f"{r}: {w}" for w in result.warnings if "lack of fit" not in w.lower()]
                p = _lack_of_fit_p(fit)
                if p is not None and p < 0.05:
                    self.lack_of_fit.add(r)
                    self.notes.append(f"{r}: the {model} model shows significant lack of fit (p = {p:.3g}); "
                                      "compare it with a GP by cross-validation (optimize and predict "
                                      "show it)")

    def region(self, args):
        from doe.optimize.region import make_region

        region = make_region(self.factors, args.region, coded_runs=self.design,
                             bounds=_bounds(args.bound, "--bound"), constraints=args.constraint,
                             radius=args.radius)
        if region.radius is not None:
            self.notes.append(f"region: {region.describe()}")
        return region

    def cv(self, args, response):
        from doe.optimize.gp import cross_validate

        if self.data is None:
            raise UserError("--cv needs the runs table, not a saved model")
        fit = self.fits.get(response)
        if fit is None:
            from doe.fit import fit_model

            fit = fit_model(self.data, response, self.factors, block=self.block or None)
        folds = "loo" if str(args.cv).lower() == "loo" else _int(args.cv, "--cv")
        return cross_validate(self.factors, response, self.design, fit.y, fit.terms, folds=folds,
                              seed=args.seed, lack_of_fit_p=_lack_of_fit_p(fit))


def _model_choice(args, responses, forced=None) -> dict:
    """``{response: model}`` from ``--model MODEL`` (all) and ``--model RESPONSE=MODEL``."""
    if forced is not None:
        return {r: forced for r in responses}
    default, own = args.default_model, {}
    for m in args.model:
        name, eq, rest = m.partition("=")
        if eq and name.strip().isidentifier():
            if name.strip() not in responses:
                raise UserError(f"--model {m!r}: {name.strip()!r} is not one of the responses "
                                f"({', '.join(responses)})")
            own[name.strip()] = rest.strip()
        else:
            default = m
    return {r: own.get(r, default) for r in responses}


def _lack_of_fit_p(fit):
    try:
        table = fit.anova()
    except Exception:  # a fit without replicates has no lack-of-fit row; nothing to say
        return None
    row = table[table["source"] == "Lack of Fit"]
    if row.empty or row["p"].isna().all():
        return None
    return float(row["p"].iloc[0])


def _int(text, where):
    try:
        return int(text)
    except (TypeError, ValueError):
        raise UserError(f"{where} {text!r}: expected a whole number") from None


def _float(text, where):
    import numpy as np

    try:
        v = float(text)
    except (TypeError, ValueError):
        raise UserError(f"{where}: {text!r} is not a number") from None
    if not np.isfinite(v):
        raise UserError(f"{where}: {text!r} is not a finite number")
    return v


def _bounds(specs, where) -> dict:
    out = {}
    for s in specs:
        name, eq, rest = s.partition("=")
        parts = rest.split(":")
        if not eq or len(parts) != 2:
            raise UserError(f"{where} {s!r}: expected NAME=LOW:HIGH, e.g. removal_rate=0:100")
        out[name.strip()] = (_float(parts[0], f"{where} {s!r}"), _float(parts[1], f"{where} {s!r}"))
    return out


def _settings(text: str, factors, design, extrapolate: bool):
    """``--at width=75,air_speed=8.9`` -> one coded row; every factor required, within the data."""
    import numpy as np

    index = {f.name: j for j, f in enumerate(factors)}
    x = np.full(len(factors), np.nan)
    for piece in str(text).split(","):
        name, eq, val = piece.partition("=")
        name = name.strip()
        if not eq:
            raise UserError(f"--at {text!r}: expected NAME=VALUE pairs separated by commas")
        if name not in index:
            raise UserError(f"--at {name}: {name!r} is not a factor (factors: {', '.join(index)})")
        f = factors[index[name]]
        x[index[name]] = f.to_coded(_float(val, f"--at {name}"))
    missing = [f.name for f in factors if np.isnan(x[index[f.name]])]
    if missing:
        raise UserError(f"--at: no value for {', '.join(missing)}; give every factor, e.g. "
                        + ",".join(f"{f.name}={f.centre:g}" for f in factors))
    if design is not None and not extrapolate:
        lo, hi = design.min(axis=0), design.max(axis=0)
        for j, f in enumerate(factors):
            if x[j] < lo[j] - 1e-9 or x[j] > hi[j] + 1e-9:
                unit = f" {f.unit}" if f.unit else ""
                raise UserError(f"--at {f.name}={f.to_actual(x[j]):g}{unit} is outside the data's range "
                                f"({f.to_actual(lo[j]):g} to {f.to_actual(hi[j]):g}{unit}); "
                                "use --extrapolate to predict there anyway")
    return x


def _goals(specs, study, what="--response"):
    from doe.optimize.problem import complete_goals

    return complete_goals(list(specs), study.observed, study.models, what)


def _emit(args, obj: dict, text: str) -> None:
    if args.json:
        from doe.jsonable import jsonable

        json.dump(jsonable(obj), sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(text.rstrip() + "\n")


def _notes(study, extra=()) -> None:
    for n in list(study.notes) + list(extra):
        print(f"note: {n}", file=sys.stderr)


# -- commands ---------------------------------------------------------------------------
def cmd_optimize(args) -> int:
    from doe.optimize.problem import optimize_fits

    names = [s.split(":")[0].strip() for s in args.response]
    study = _Study(args, names)
    region = study.region(args)
    physical = {k: v for k, v in _bounds(args.physical, "--physical").items()}
    for name in physical:
        if name not in names:
            raise UserError(f"--physical {name}: not one of the responses ({', '.join(names)})")
    if args.starts < 0 or args.solutions < 1:
        raise UserError("--starts must be >= 0 and --solutions >= 1")
    res = optimize_fits(study.models, args.response, region=region, design_coded=study.design,
                        observed=study.observed, physical=physical, factor_goals=study.factor_goal_specs,
                        seed=args.seed, n_random=args.starts, level=args.level, max_solutions=args.solutions)
    goals = list(res.goals)
    out = res.to_dict()
    lines = [f"Optimisation: {len(res.solutions)} distinct solution(s) from {res.n_starts} starts "
             f"(seed {res.seed}), region {region.describe()}"]
    for s in res.solutions:
        lines.append(f"\n#{s.rank}  desirability {s.desirability:.4f}")
        for f in region.factors:
            unit = f" {f.unit}" if f.unit else ""
            lines.append(f"  {f.name:<14} {s.actual[f.name]:>12.5g}{unit:<6} (coded {s.coded[f.name]:+.4f})")
        pct = int(round(100 * args.level))
        for n, r in s.responses.items():
            lines.append(f"  {n:<14} {r['pred']:>12.5g}  {pct}% CI [{r['ci_low']:.5g}, {r['ci_high']:.5g}]  "
                         f"{pct}% PI [{r['pi_low']:.5g}, {r['pi_high']:.5g}]  d={r['desirability']:.4f}")
        for n, d in s.factor_desirability.items():
            lines.append(f"  goal on factor {n}: d={d:.4f}")
        for w in s.warnings:
            lines.append(f"  warning: {w}")
    if args.overlay:
        from doe.optimize.feasible import feasible_grid
        from doe.optimize.suggest import write_plan

        axes = [a.strip() for a in args.overlay.split(",")]
        if len(axes) != 2:
            raise UserError(f"--overlay {args.overlay!r}: expected two factor names X,Y")
        grid = feasible_grid(study.models, goals, region, axes[0], axes[1],
                             held_coded=res.best.coded, n=41)
        path = args.overlay_out or "overlay.csv"
        write_plan(path, grid.to_frame())
        out["overlay"] = {"file": path, "feasible_fraction": grid.feasible_fraction}
        lines.append(f"\noverlay grid ({axes[0]} x {axes[1]}, others at solution #1) written to {path}; "
                     f"feasible fraction {grid.feasible_fraction:.3f}")
    gp = {n for n, m in _model_choice(args, names).items() if str(m).strip().lower() == "gp"}
    compare = [n for n in names if args.cv or n in gp or n in study.lack_of_fit]
    if compare:
        out["cv"] = {}
        args.cv = args.cv or "loo"
        for n in compare:
            cv = study.cv(args, n)
            out["cv"][n] = cv.to_dict()
            lines.append(f"\ncross-validation ({cv.scheme}) for {n}:\n" + cv.table.to_string(index=False))
            lines += [f"note: {t}" for t in cv.notes]
    _notes(study, res.notes)
    _emit(args, out, "\n".join(lines))
    return 0


def cmd_predict(args) -> int:
    from doe.optimize.models import predict_frame
    from doe.optimize.search import in_convex_hull

    study = _Study(args, [args.response])
    model = study.models[args.response]
    x = _settings(args.at, study.factors, study.design, args.extrapolate)
    row = predict_frame(model, x[None, :], level=args.level).iloc[0]
    out = {k: float(row[k]) for k in ("pred", "se_fit", "ci_low", "ci_high", "pi_low", "pi_high")}
    warn = []
    if study.design is not None and not in_convex_hull(study.design, x):
        warn.append("the setting lies outside the convex hull of the runs: the prediction extrapolates")
    pct = int(round(100 * args.level))
    text = (f"{args.response} at {args.at}\n  predicted {out['pred']:.6g} (se {out['se_fit']:.4g})\n"
            f"  {pct}% CI [{out['ci_low']:.6g}, {out['ci_high']:.6g}]\n"
            f"  {pct}% PI [{out['pi_low']:.6g}, {out['pi_high']:.6g}]")
    gp = str(_model_choice(args, [args.response])[args.response]).strip().lower() == "gp"
    if args.cv or ((gp or args.response in study.lack_of_fit) and study.data is not None):
        args.cv = args.cv or "loo"  # a GP is always shown beside the quadratic it replaces
        cv = study.cv(args, args.response)
        text += f"\ncross-validation ({cv.scheme}):\n" + cv.table.to_string(index=False)
        warn += list(cv.notes)
    _notes(study, warn)
    _emit(args, out, text)
    return 0


def cmd_canonical(args) -> int:
    from doe.optimize.canonical import canonical

    study = _Study(args, [args.response])
    res = canonical(study.models[args.response], threshold=args.threshold, region=study.region(args),
                    level=args.level)
    names = [f.name for f in study.factors]
    lines = [f"Canonical analysis of {args.response}: {res.label}",
             "stationary point:" + "".join(f"\n  {f.name:<14} coded {c:+.5f}   actual {a:.6g} {f.unit}"
                                           for f, c, a in zip(study.factors, res.stationary_coded,
                                                              res.stationary_actual)),
             f"predicted {res.predicted:.6g}  CI [{res.interval['ci_low']:.6g}, {res.interval['ci_high']:.6g}]"
             f"  PI [{res.interval['pi_low']:.6g}, {res.interval['pi_high']:.6g}]",
             f"distance from the centre {res.distance:.4g} (coded); inside the region: {res.inside_region}",
             "eigenvalues: " + ", ".join(f"{v:.5g}" for v in res.eigenvalues),
             "eigenvectors (one column per eigenvalue, one row per factor):",
             "  " + " " * 14 + " ".join(f"{v:>10.5g}" for v in res.eigenvalues)]
    for i, name in enumerate(names):
        lines.append(f"  {name:<14}" + " ".join(f"{v:>10.4f}" for v in res.eigenvectors[i, :]))
    _notes(study, res.notes)
    _emit(args, res.to_dict(), "\n".join(lines))
    return 0


def _list(text, where):
    return [_float(t, where) for t in str(text).split(",") if t.strip()]


def cmd_ridge(args) -> int:
    from doe.optimize.ridge import default_radii, ridge

    study = _Study(args, [args.response])
    region = study.region(args)
    radii = _list(args.radii, "--radii") if args.radii else default_radii(region, len(study.factors), args.steps)
    res = ridge(study.models[args.response], radii=radii, ascent=not args.descent, region=region, level=args.level)
    _notes(study, res.notes)
    _emit(args, res.to_dict(), f"Ridge analysis of {args.response} ({'ascent' if res.ascent else 'descent'}):\n"
          + path_text(res.to_frame(), study.factors, level=args.level, extra=("multiplier",)))
    return 0


def cmd_steepest(args) -> int:
    from doe.optimize.steepest import steepest

    study = _Study(args, [args.response])
    step = None
    if args.step:
        name, eq, val = args.step.partition("=")
        if not eq:
            raise UserError(f"--step {args.step!r}: expected NAME=DELTA in actual units, e.g. air_speed=0.5")
        step = (name.strip(), _float(val, f"--step {name}"))
    dist = _list(args.dist, "--dist") if args.dist else None
    res = steepest(study.models[args.response], dist=dist, ascent=not args.descent, step=step,
                   n_steps=args.steps, level=args.level)
    _notes(study, res.notes)
    _emit(args, res.to_dict(), f"Path of steepest {'ascent' if res.ascent else 'descent'} for {args.response}:\n"
          + path_text(res.to_frame(), study.factors, level=args.level))
    return 0


def cmd_suggest(args) -> int:
    from doe.optimize.suggest import axial_block, suggest_ei, write_plan

    names = [s.split(":")[0].strip() for s in args.response]
    study = _Study(args, names, model="none" if args.method == "axial" else "gp")
    data = study.data
    if data is None or study.design is None:
        raise UserError("suggest needs the runs table, not a saved model")
    if args.method == "axial":
        sug = axial_block(study.design, study.factors, alpha=args.alpha, n_center=args.centers,
                          seed=args.seed, block=_next_block(study, args))
    else:
        from doe.optimize.gp import GPSurrogate

        goals = _goals(args.response, study)
        observed = {g.name: data[g.name].to_numpy(float) for g in goals}
        gps = {r: m for r, m in study.models.items() if isinstance(m, GPSurrogate)}  # model="gp": all
        sug = suggest_ei(gps, goals, study.region(args), observed, args.runs, seed=args.seed,
                         block=_next_block(study, args))
    start = int(data["std_order"].max()) + 1 if "std_order" in data.columns else len(data) + 1
    frame = sug.to_frame(first_std_order=start)
    write_plan(args.out, frame)
    _notes(study, sug.notes)
    _emit(args, {**sug.to_dict(), "file": args.out},
          f"{len(frame)} run(s) ({sug.method}) written to {args.out}:\n" + frame.to_string(index=False))
    return 0


def _next_block(study, args) -> int:
    import numpy as np

    col = study.block or ("block" if "block" in study.data.columns else None)
    if col is None:
        return 2
    vals = np.asarray(study.data[col])
    try:
        return int(np.max(vals.astype(float))) + 1
    except ValueError:
        return len(set(vals)) + 1
