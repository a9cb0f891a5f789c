"""``doe analyze``: fit a response surface to a runs table and print the ANOVA.

    doe analyze DATA.csv --response removal_rate [--factor width=20:80:mm ...]
        [--block COLUMN | --no-block] [--model quadratic|auto|linear|2fi|cubic|"A,B,A:B"]
        [--ss-type partial|sequential] [--reduce [--alpha-out 0.1]] [--transform ln]
        [--json] [--save MODEL.json]
    doe analyze DATA.csv --response y --orthogonal A,B,C [--empty e1] [--goal maximize]
"""

from __future__ import annotations

import json
import sys

from graindoe.commands._options import (
    add_factor_option,
    add_model_options,
    choose_factors_cli,
)


def register(subparsers) -> None:
    p = subparsers.add_parser("analyze", help="fit a response surface: ANOVA, fit statistics, equation, diagnostics",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("data", help="runs table (.csv or .xlsx): factor columns in actual units and the response")
    p.add_argument("--response", required=True, help="response column, e.g. removal_rate")
    add_factor_option(p)
    add_model_options(p)
    p.add_argument("--orthogonal", default=None, metavar="COL,COL",
                   help="orthogonal-array study: range analysis and ANOVA of these level columns")
    p.add_argument("--empty", default="", metavar="COL,COL", help="with --orthogonal: empty columns pooled as error")
    p.add_argument("--goal", default="maximize", choices=["maximize", "minimize"], help="with --orthogonal")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the text report")
    p.add_argument("--save", default=None, metavar="PATH",
                   help="save the fitted model as JSON for doe optimize/predict")
    p.add_argument("--bounds", default=None, metavar="LOW:HIGH",
                   help="physical bounds of the response (e.g. 0:100 for a percentage): warns when fitted values "
                        "leave them and compares the logit between them with the untransformed fit (PRESS on "
                        "the original scale)")
    p.set_defaults(func=run)


def _bounds(text):
    from doe.errors import UserError

    if text is None:
        return None
    parts = str(text).split(":")
    try:
        lo, hi = (float(v) for v in parts)
    except ValueError:
        raise UserError(f"--bounds {text!r}: expected LOW:HIGH, e.g. 0:100") from None
    if not lo < hi:
        raise UserError(f"--bounds {text!r}: LOW must be below HIGH")
    return lo, hi


def _cols(text: str) -> list[str]:
    return [c.strip() for c in text.split(",") if c.strip()]


def run(args) -> int:
    # imported here, not at the top, so `doe --help` does not load pandas and scipy
    from doe.analysis import analyze
    from doe.data import check_response, read_table
    from doe.fit import save_model
    from doe.text import analysis_text

    bounds = _bounds(args.bounds)
    data = read_table(args.data)
    check_response(data, args.response)
    if args.orthogonal:
        return _run_orthogonal(args, data)
    block = False if args.no_block else args.block
    choice = choose_factors_cli(data, [args.response], args.factor, "analyze",
                                exclude=[block] if isinstance(block, str) else ())
    factors = list(choice.factors) if choice else None
    model = args.model if "," not in args.model else _cols(args.model)
    result = analyze(data, args.response, factors, model=model, block=block, reduce=args.reduce,
                     alpha_out=args.alpha_out, transform=args.transform, ss_type=args.ss_type,
                     curvature=args.curvature, bounds=bounds)
    if args.save:
        save_model(result.fit, args.save)
    if args.json:
        for piece in result.json_chunks():
            sys.stdout.write(piece)
        sys.stdout.write("\n")
    else:
        print(analysis_text(result))
    return 0


def _default(v):
    import numpy as np

    if isinstance(v, np.generic):
        return v.item()
    raise TypeError(f"not JSON serialisable: {type(v).__name__}")


def _run_orthogonal(args, data) -> int:
    from doe.orthogonal import orthogonal_anova, range_analysis
    from doe.text import anova_text

    cols = _cols(args.orthogonal)
    ra = range_analysis(data, cols, args.response, args.goal)
    table = orthogonal_anova(data, cols, args.response, _cols(args.empty))
    if args.json:
        out = {"n": len(data), "response": args.response, "range_analysis": ra.to_dict(),
               "anova": _records(table)}
        print(json.dumps(out, allow_nan=False, default=_default))
        return 0
    lines = [f"Orthogonal-array analysis of {args.response} ({len(data)} runs, goal: {ra.goal})", "",
             "Range analysis", f"{'factor':<16}{'level':>10}{'n':>5}{'K':>14}{'k_bar':>14}"]
    for r in ra.levels.to_dict(orient="records"):
        lines.append(f"{r['factor']:<16}{str(r['level']):>10}{r['n']:>5}{r['K']:>14.4g}{r['k_bar']:>14.4g}")
    lines += ["", f"{'factor':<16}{'R':>12}{'rank':>6}{'best level':>12}"]
    for r in ra.ranges.sort_values("rank").to_dict(orient="records"):
        lines.append(f"{r['factor']:<16}{r['R']:>12.4g}{r['rank']:>6}{str(r['best_level']):>12}")
    lines += ["", anova_text(table)]
    print("\n".join(lines))
    return 0


def _records(df):
    from doe.jsonable import records

    return records(df)
