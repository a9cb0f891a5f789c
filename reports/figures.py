"""Report figures as PNG bytes, drawn with matplotlib's Agg canvas (no display, no pyplot).

Every function takes plain arrays in actual units (the caller evaluates the model) and
returns a :class:`ReportFigure`. Sizes and fonts are chosen to stay legible when a
figure is printed one column wide (about 8 cm): 5 x 3.8 in at 150 dpi, 10 pt text.
Not using pyplot keeps no global state, so reports can be drawn from threads.
"""

from __future__ import annotations

import io
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from scipy import stats

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

DPI = 150
SIZE = (5.0, 3.8)
_RC: dict[RcKeyType, Any] = {"font.size": 10, "axes.titlesize": 10, "axes.labelsize": 10, "legend.fontsize": 8}
_POINT = dict(s=22, c="#c0392b", edgecolors="black", linewidths=0.4, zorder=5)
_LIMIT = dict(color="#c0392b", lw=1.0, ls="--")


@dataclass(frozen=True, eq=False)
class ReportFigure:
    """One figure: ``key`` is the PNG file stem, ``png`` the encoded image."""

    key: str
    title: str
    png: bytes
    caption: str = ""

    def to_dict(self) -> dict:
        return {"key": self.key, "title": self.title, "caption": self.caption, "png_bytes": len(self.png)}


def _new(size=SIZE, projection=None):
    fig = Figure(figsize=size, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection=projection) if projection else fig.add_subplot()
    return fig, ax


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def _done(fig, key, title, caption) -> ReportFigure:
    return ReportFigure(key=key, title=title, png=_png(fig), caption=caption)


def _style(fn):
    """Apply the report's font sizes around one figure's drawing."""
    import matplotlib

    def wrapped(*args, **kwargs):
        with matplotlib.rc_context(_RC):
            return fn(*args, **kwargs)

    wrapped.__name__, wrapped.__doc__ = fn.__name__, fn.__doc__
    return wrapped


def _wrap(text: str, width: int = 62) -> str:
    """Long "held at ..." notes broken into lines that fit a one-column figure."""
    return "\n".join(textwrap.wrap(text, width)) if text else ""


def _label_points(ax, xs, ys, labels):
    for x, y, lab in zip(xs, ys, labels):
        ax.annotate(str(lab), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)


# -- diagnostics ----------------------------------------------------------------------
@_style
def normal_probability_plot(ext_student, runs, *, key, response_label, outliers=()) -> ReportFigure:
    """Normal % probability of externally studentized residuals (Blom positions
    (i - 3/8)/(n + 1/4)); a straight line means normal errors."""
    r = np.asarray(ext_student, float)
    order = np.argsort(r)
    n = r.size
    q = stats.norm.ppf((np.arange(1, n + 1) - 0.375) / (n + 0.25))
    fig, ax = _new()
    ax.scatter(r[order], q, **_POINT)
    q1, q3 = np.percentile(r, [25, 75])
    z1, z3 = stats.norm.ppf([0.25, 0.75])
    if q3 > q1:
        xs = np.array([r.min(), r.max()])
        ax.plot(xs, z1 + (xs - q1) * (z3 - z1) / (q3 - q1), color="#2c3e50", lw=1)
    probs = np.array([1, 5, 10, 20, 30, 50, 70, 80, 90, 95, 99])
    ax.set_yticks(stats.norm.ppf(probs / 100), [f"{p:g}" for p in probs])
    ax.set_xlabel("Externally studentized residuals")
    ax.set_ylabel("Normal % probability")
    ax.set_title(f"Normal plot of residuals: {response_label}")
    ax.grid(alpha=0.3)
    idx = [i for i, run in enumerate(runs) if run in set(outliers)]
    pos = {int(j): q[k] for k, j in enumerate(order)}
    _label_points(ax, r[idx], [pos[i] for i in idx], [runs[i] for i in idx])
    return _done(fig, key, "Normal plot of residuals", "Points near the line: residuals are close to normal.")


@_style
def residuals_vs_predicted_plot(pred, ext_student, runs, *, key, response_label, limit, outliers=()) -> ReportFigure:
    """Externally studentized residuals against predicted values, with the outlier limits."""
    fig, ax = _new()
    ax.scatter(pred, ext_student, **_POINT)
    _limits(ax, limit)
    ax.axhline(0, color="grey", lw=0.8)
    ax.set_xlabel(f"Predicted {response_label}")
    ax.set_ylabel("Externally studentized residuals")
    ax.set_title("Residuals vs. predicted")
    _mark_outliers(ax, pred, ext_student, runs, outliers)
    return _done(fig, key, "Residuals vs. predicted",
                 f"Dashed lines: outlier limits ±{limit:.2f} (Bonferroni t, 5 %). A funnel shape asks for a transform.")


@_style
def residuals_vs_run_plot(run_order, ext_student, runs, *, key, limit, outliers=()) -> ReportFigure:
    """Externally studentized residuals in run order: a trend means drift during the study."""
    fig, ax = _new()
    order = np.argsort(run_order)
    ro, r = np.asarray(run_order, float)[order], np.asarray(ext_student, float)[order]
    ax.plot(ro, r, color="#7f8c8d", lw=0.8)
    ax.scatter(ro, r, **_POINT)
    _limits(ax, limit)
    ax.axhline(0, color="grey", lw=0.8)
    ax.set_xlabel("Run number")
    ax.set_ylabel("Externally studentized residuals")
    ax.set_title("Residuals vs. run")
    _mark_outliers(ax, run_order, ext_student, runs, outliers)
    return _done(fig, key, "Residuals vs. run", "A trend or runs of one sign point to drift over time.")


@_style
def predicted_vs_actual_plot(actual, pred, *, key, response_label) -> ReportFigure:
    fig, ax = _new()
    ax.scatter(actual, pred, **_POINT)
    lo = float(min(np.min(actual), np.min(pred)))
    hi = float(max(np.max(actual), np.max(pred)))
    pad = 0.04 * (hi - lo or 1.0)
    ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], color="#2c3e50", lw=1)
    ax.set_xlim(lo - pad, hi + pad)
    ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlabel(f"Actual {response_label}")
    ax.set_ylabel(f"Predicted {response_label}")
    ax.set_title("Predicted vs. actual")
    ax.grid(alpha=0.3)
    return _done(fig, key, "Predicted vs. actual", "Points on the diagonal: the model reproduces the runs.")


@_style
def box_cox_plot(lambdas, ln_rss, *, key, best, ci_low, ci_high, current=1.0, ci_line=None) -> ReportFigure:
    """ln(residual SS) of the Box-Cox transformed response against lambda, with the
    optimum, its confidence interval and the current transform."""
    fig, ax = _new()
    ax.plot(lambdas, ln_rss, color="#2c3e50", lw=1.4)
    if ci_line is not None:
        ax.axhline(ci_line, color="grey", lw=0.8, ls=":")
    for x, style, lab in ((best, "-", f"best λ = {best:.2f}"), (ci_low, "--", f"CI low {ci_low:.2f}"),
                          (ci_high, "--", f"CI high {ci_high:.2f}"), (current, ":", f"current λ = {current:g}")):
        if x is not None and np.isfinite(x):
            ax.axvline(x, color="#c0392b" if "current" not in lab else "#27ae60", ls=style, lw=1, label=lab)
    ax.set_xlabel("Lambda")
    ax.set_ylabel("ln(residual SS)")
    ax.set_title("Box-Cox plot for power transforms")
    ax.legend(loc="best")
    ax.grid(alpha=0.3)
    return _done(fig, key, "Box-Cox plot",
                 "If the current lambda lies inside the confidence interval, no transform is needed.")


@_style
def cooks_distance_plot(run_order, cooks, runs, *, key, limit) -> ReportFigure:
    """Cook's distance per run; the limit is the median of F(p, n - p) (Cook, 1977)."""
    fig, ax = _new()
    ro = np.asarray(run_order, float)
    d = np.asarray(cooks, float)
    ax.vlines(ro, 0, d, color="#2c3e50", lw=1.2)
    ax.scatter(ro, d, **_POINT)
    ax.axhline(limit, **_LIMIT)
    ax.set_xlabel("Run number")
    ax.set_ylabel("Cook's distance")
    ax.set_title("Cook's distance")
    big = d > limit
    _label_points(ax, ro[big], d[big], np.asarray(runs, dtype=object)[big])
    return _done(fig, key, "Cook's distance",
                 f"Dashed line: {limit:.2f}, the median of F(p, n-p); runs above it move the fit strongly.")


def _limits(ax, limit):
    if limit is not None and np.isfinite(limit):
        ax.axhline(limit, **_LIMIT)
        ax.axhline(-limit, **_LIMIT)


def _mark_outliers(ax, xs, ys, runs, outliers):
    out = set(outliers)
    idx = [i for i, run in enumerate(runs) if run in out]
    _label_points(ax, np.asarray(xs)[idx], np.asarray(ys)[idx], [runs[i] for i in idx])


# -- model graphs ---------------------------------------------------------------------
@_style
def contour_plot(x, y, z, *, key, x_label, y_label, response_label, points=None, held="") -> ReportFigure:
    """Filled contours of the prediction ``z`` (shape len(y) x len(x)) over two factors
    in actual units; ``points`` are the design points (x, y) shown on this plane."""
    fig, ax = _new()
    cs = ax.contourf(x, y, z, levels=12, cmap="viridis")
    lines = ax.contour(x, y, z, levels=cs.levels, colors="white", linewidths=0.5)
    ax.clabel(lines, inline=True, fontsize=7, fmt="%.4g")
    fig.colorbar(cs, ax=ax, label=response_label)
    if points is not None and len(points):
        pts = np.asarray(points, float)
        # corner runs sit on the frame: unclipped, so they show whole
        ax.scatter(pts[:, 0], pts[:, 1], marker="o", s=30, c="#e74c3c", edgecolors="white",
                   linewidths=0.8, zorder=5, clip_on=False)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.set_title(f"{response_label}" + (f"\n{_wrap(held)}" if held else ""))
    return _done(fig, key, f"Contour: {x_label} × {y_label}",
                 (held + "; " if held else "") + "red dots: design points on this plane")


@_style
def surface_plot(x, y, z, *, key, x_label, y_label, response_label, points=None, held="") -> ReportFigure:
    """The same surface in 3-D; design points drawn at their observed response
    (``points`` rows are x, y, observed)."""
    fig, ax = _new(size=(5.2, 4.2), projection="3d")
    xx, yy = np.meshgrid(x, y)
    ax.plot_surface(xx, yy, z, cmap="viridis", linewidth=0, antialiased=True, alpha=0.9)
    if points is not None and len(points):
        pts = np.asarray(points, float)
        ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], c="#e74c3c", s=18, depthshade=False, edgecolors="black",
                   linewidths=0.3)
    ax.set_xlabel(x_label, labelpad=6)
    ax.set_ylabel(y_label, labelpad=6)
    ax.set_zlabel(response_label, labelpad=6)
    ax.tick_params(labelsize=8)
    ax.set_title(_wrap(held), fontsize=9)
    ax.view_init(elev=25, azim=-130)
    return _done(fig, key, f"Surface: {x_label} × {y_label}", held)


@_style
def perturbation_plot(deviation, curves: Mapping[str, np.ndarray], *, key, response_label,
                      reference="") -> ReportFigure:
    """Each factor moved alone from the reference point, in coded deviation -1..+1."""
    fig, ax = _new()
    for name, yv in curves.items():
        ax.plot(deviation, yv, lw=1.6, label=name)
    ax.set_xlabel("Deviation from reference point (coded units)")
    ax.set_ylabel(response_label)
    ax.set_title("Perturbation" + (f"\n{_wrap(reference)}" if reference else ""))
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    return _done(fig, key, "Perturbation", "A steep curve marks a factor the response is sensitive to.")


@_style
def effect_plot(x, pred, ci_low, ci_high, *, key, x_label, response_label, points=None, held="") -> ReportFigure:
    """One-factor effect with its 95 % confidence band; ``points`` (x, observed)."""
    fig, ax = _new()
    ax.fill_between(x, ci_low, ci_high, color="#3498db", alpha=0.25, label="95 % CI of the mean")
    ax.plot(x, pred, color="#2c3e50", lw=1.6, label="prediction")
    if points is not None and len(points):
        pts = np.asarray(points, float)
        ax.scatter(pts[:, 0], pts[:, 1], label="design points", **_POINT)
    ax.set_xlabel(x_label)
    ax.set_ylabel(response_label)
    ax.set_title("One factor" + (f"\n{_wrap(held)}" if held else ""))
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    return _done(fig, key, f"One factor: {x_label}", held)


@_style
def desirability_ramps_plot(ramps: Sequence[Mapping], *, key) -> ReportFigure:
    """One panel per goal: desirability d against the response or factor value, the
    solution's value marked. Each ramp is ``{label, x, d, value, goal}``."""
    n = max(len(ramps), 1)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    # never smaller than the other figures, so a lone ramp is not blown up on the page
    fig = Figure(figsize=(max(3.2 * cols, SIZE[0]), max(2.5 * rows, SIZE[1])), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    for i, ramp in enumerate(ramps):
        ax = fig.add_subplot(rows, cols, i + 1)
        ax.plot(ramp["x"], ramp["d"], color="#2c3e50", lw=1.6)
        v = ramp.get("value")
        if v is not None and np.isfinite(v):
            ax.axvline(v, color="#c0392b", lw=1, ls="--")
            ax.set_title(f"{ramp['label']}: {ramp.get('goal', '')}\nat {v:.4g}", fontsize=9)
        else:
            ax.set_title(f"{ramp['label']}: {ramp.get('goal', '')}", fontsize=9)
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel(ramp.get("x_label", ramp["label"]))
        ax.set_ylabel("desirability")
        ax.grid(alpha=0.3)
    return _done(fig, key, "Desirability ramps", "Dashed line: the best solution's value.")


@_style
def overlay_plot(x, y, feasible, *, key, x_label, y_label, solution=None, held="", bounds=None) -> ReportFigure:
    """Feasible region (all responses within their limits) shaded on a factor plane."""
    fig, ax = _new()
    mask = np.asarray(feasible, float)
    ax.contourf(x, y, mask, levels=[-0.5, 0.5, 1.5], colors=["#d5d8dc", "#f4d03f"])
    ax.contour(x, y, mask, levels=[0.5], colors="black", linewidths=1)
    if bounds:
        for name, zz, lim in bounds:
            cs = ax.contour(x, y, zz, levels=[lim], colors="#2c3e50", linewidths=0.8, linestyles="--")
            ax.clabel(cs, fmt={lim: f"{name} = {lim:g}"}, fontsize=7)
    if solution is not None:
        ax.scatter([solution[0]], [solution[1]], marker="*", s=160, c="#c0392b", edgecolors="black", zorder=6,
                   clip_on=False)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.set_title("Overlay: feasible region (yellow)" + (f"\n{_wrap(held)}" if held else ""))
    return _done(fig, key, f"Overlay: {x_label} × {y_label}",
                 "Yellow: every response within its limits; dashed: each limit; star: the best solution.")


@_style
def run_times_plot(runs, seconds, *, key) -> ReportFigure:
    """Wall time of each simulated run, with the mean."""
    fig, ax = _new()
    t = np.asarray(seconds, float)
    ax.bar(np.asarray(runs, float), t, color="#5d6d7e", width=0.8)
    if t.size:
        ax.axhline(float(np.nanmean(t)), color="#c0392b", lw=1, ls="--", label=f"mean {np.nanmean(t):.3g} s")
        ax.legend(loc="upper right")
    ax.set_xlabel("Run number")
    ax.set_ylabel("Wall time [s]")
    ax.set_title("Run time per run")
    ax.grid(alpha=0.3, axis="y")
    return _done(fig, key, "Run time per run", "Wall-clock seconds from the study's ledger.")
