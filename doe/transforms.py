"""Response transforms (as Design-Expert offers them) and the Box-Cox search.

A transform is fitted on ``y' = f(y)``; predictions are turned back with ``f^-1``.
Spec strings (``--transform``): ``none``, ``log10`` (alias ``log``), ``ln``, ``sqrt``,
``inverse``, ``power:LAMBDA``, ``logit`` (bounds [0, 100] when the data exceed 1,
else [0, 1]), ``logit:LOW:HIGH``; ``log10``/``ln``/``sqrt``/``power`` take an optional
``+K`` constant added first, e.g. ``ln+1``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from doe.dist import chi2_ppf
from doe.errors import UserError

_SIMPLE = {"none": ("none", 1.0), "log": ("log10", 0.0), "log10": ("log10", 0.0),
           "ln": ("ln", 0.0), "sqrt": ("power", 0.5), "inverse": ("power", -1.0),
           "power": ("power", None)}


@dataclass(frozen=True)
class Transform:
    """``kind`` in none, log10, ln, power, logit; ``lam`` the power; ``k`` a constant
    added before the transform (response units); ``lower``/``upper`` logit bounds."""

    kind: str = "none"
    lam: float = 1.0
    k: float = 0.0
    lower: float = 0.0
    upper: float = 100.0

    @property
    def label(self) -> str:
        shift = f"+{self.k:g}" if self.k else ""
        if self.kind == "none":
            return "none"
        if self.kind == "power":
            if self.lam == 0.5:
                return f"sqrt{shift}"
            if self.lam == -1.0:
                return f"inverse{shift}"
            return f"power:{self.lam:g}{shift}"
        if self.kind == "logit":
            return f"logit:{self.lower:g}:{self.upper:g}"
        return f"{self.kind}{shift}"

    def check(self, y: np.ndarray, where: str = "response") -> None:
        """Raise a UserError naming the first value the transform cannot take."""
        y = np.asarray(y, dtype=float)
        if self.kind == "logit":
            bad = np.flatnonzero((y <= self.lower) | (y >= self.upper))
            if bad.size:
                i = bad[0]
                raise UserError(f"{where} row {i + 1}: value {y[i]:g} is not strictly inside the logit "
                                f"bounds ({self.lower:g}, {self.upper:g}); use logit:LOW:HIGH with wider bounds")
            return
        if self.kind in ("log10", "ln") or (self.kind == "power" and self.lam <= 0):
            bad = np.flatnonzero(y + self.k <= 0)
        elif self.kind == "power" and self.lam != int(self.lam):
            bad = np.flatnonzero(y + self.k < 0)
        else:
            return
        if bad.size:
            i = bad[0]
            raise UserError(f"{where} row {i + 1}: value {y[i]:g} (+k={self.k:g}) is out of the domain of "
                            f"transform {self.label}; add a constant, e.g. {self.kind}+{max(1.0, -y.min() + 1):g}")

    def forward(self, y):
        y = np.asarray(y, dtype=float)
        if self.kind == "none":
            return y.copy()
        if self.kind == "log10":
            return np.log10(y + self.k)
        if self.kind == "ln":
            return np.log(y + self.k)
        if self.kind == "power":
            return (y + self.k) ** self.lam
        return np.log((y - self.lower) / (self.upper - y))

    def inverse(self, z):
        z = np.asarray(z, dtype=float)
        if self.kind == "none":
            return z.copy()
        if self.kind == "log10":
            return 10.0 ** z - self.k
        if self.kind == "ln":
            return np.exp(z) - self.k
        if self.kind == "power":
            with np.errstate(invalid="ignore", divide="ignore"):
                return np.sign(z) * np.abs(z) ** (1.0 / self.lam) - self.k
        return self.lower + (self.upper - self.lower) / (1.0 + np.exp(-z))

    def to_dict(self) -> dict:
        return {"kind": self.kind, "lam": self.lam, "k": self.k, "lower": self.lower,
                "upper": self.upper, "label": self.label}

    @classmethod
    def from_dict(cls, d: dict) -> Transform:
        return cls(kind=d["kind"], lam=float(d["lam"]), k=float(d["k"]),
                   lower=float(d["lower"]), upper=float(d["upper"]))


NONE = Transform()


def _num(text: str, spec: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise UserError(f"transform {spec!r}: {text!r} is not a number") from None
    if not np.isfinite(v):
        raise UserError(f"transform {spec!r}: {text!r} is not finite")
    return v


def parse_transform(spec, y: Sequence[float] | None = None) -> Transform:
    """A Transform from a spec string (see the module docstring) or a Transform."""
    if spec is None:
        return NONE
    if isinstance(spec, Transform):
        return spec
    raw = str(spec).strip().lower()
    base, plus, shift = raw.partition("+")
    head, _, rest = base.partition(":")
    k = _num(shift, spec) if plus else 0.0
    if head == "logit":
        if plus:
            raise UserError(f"transform {spec!r}: logit takes bounds (logit:LOW:HIGH), not +K")
        if rest:
            parts = rest.split(":")
            if len(parts) != 2:
                raise UserError(f"transform {spec!r}: expected logit:LOW:HIGH, e.g. logit:0:100")
            lo, hi = (_num(p, spec) for p in parts)
        else:
            big = y is not None and np.nanmax(np.asarray(y, dtype=float)) > 1.0
            lo, hi = (0.0, 100.0) if big or y is None else (0.0, 1.0)
        if not lo < hi:
            raise UserError(f"transform {spec!r}: lower bound {lo:g} must be below upper {hi:g}")
        return Transform("logit", 1.0, 0.0, lo, hi)
    if head not in _SIMPLE:
        raise UserError(f"unknown transform {spec!r}: use none, log10, ln, sqrt, inverse, "
                        "power:LAMBDA, logit or logit:LOW:HIGH")
    kind, simple_lam = _SIMPLE[head]
    lam = 1.0 if simple_lam is None else simple_lam  # (power: given after the colon, below)
    if head == "power":
        if not rest:
            raise UserError(f"transform {spec!r}: give the power, e.g. power:0.5")
        lam = _num(rest, spec)
        if lam == 0:
            kind, lam = "ln", 1.0
    elif rest:
        raise UserError(f"transform {spec!r}: {head} takes no ':' argument")
    if kind == "none" and plus:
        raise UserError(f"transform {spec!r}: 'none' takes no constant")
    return Transform(kind, float(lam), k)


# -- Box-Cox -----------------------------------------------------------------------
# Design-Expert's standard powers (Stat-Ease, "Box-Cox Plot")
_STANDARD = ((1.0, "none"), (0.5, "sqrt"), (0.0, "ln"), (-0.5, "power:-0.5"), (-1.0, "inverse"))


@dataclass(frozen=True)
class BoxCoxResult:
    """Profile log-likelihood of the Box-Cox power ``lam`` for a given model matrix.

    ``llf(lam) = -n/2 ln(SSE(lam)/n) + (lam - 1) sum(ln(y + k))`` (Box & Cox 1964),
    maximised on a grid then refined; ``ci_low``/``ci_high`` bound the lambdas whose
    llf is within chi2(1, level)/2 of the maximum. ``recommended`` follows Design-Expert:
    of the standard powers 1 (none), 0.5 (sqrt), 0 (ln), -0.5, -1 (inverse), the one
    inside the CI nearest the best lambda, else ``power:<best lambda>``.
    """

    lam_best: float
    ci_low: float
    ci_high: float
    level: float
    k: float
    recommended: str
    lambdas: tuple
    llf: tuple
    ln_sse: tuple

    def to_dict(self) -> dict:
        return {"lambda": self.lam_best, "ci_low": self.ci_low, "ci_high": self.ci_high,
                "level": self.level, "k": self.k, "recommended": self.recommended}


def boxcox_llf(lam: float, y: np.ndarray, X: np.ndarray, q: np.ndarray | None = None) -> float:
    """Box-Cox profile log-likelihood of ``lam`` for the regression of y on X.

    ``q``: the orthonormal factor of X's QR, when the caller has it (the residual is
    then ``z - q q'z``, two matrix-vector products instead of a least-squares solve).
    """
    y = np.asarray(y, dtype=float)
    z = np.log(y) if lam == 0 else (y ** lam - 1.0) / lam
    if q is None:
        q = np.linalg.qr(X)[0]
    return _profile_llf(z, q, lam, float(np.sum(np.log(y))))


def _profile_llf(z: np.ndarray, q: np.ndarray, lam: float, sum_log: float) -> float:
    """Box-Cox profile log-likelihood from the transformed response z and an orthonormal
    basis q of the model's columns (SSE = |z|^2 - |q'z|^2, one matrix-vector product)."""
    n = z.size
    qz = q.T @ z
    zz = float(z @ z)
    sse = zz - float(qz @ qz)
    if sse < 1e-6 * zz:  # cancellation: take the residual itself
        r = z - q @ qz
        sse = float(r @ r)
    return -0.5 * n * np.log(sse / n) + (lam - 1.0) * sum_log


_GRID = np.linspace(-3.0, 3.0, 121)


def _llf_grid(grid, y, q, batch: int = 8) -> np.ndarray:
    """boxcox_llf over a grid of lambdas, a batch of lambdas per matrix product."""
    n = y.size
    logy = np.log(y)
    sum_log = float(np.sum(logy))
    out = np.empty(len(grid))
    for s in range(0, len(grid), batch):
        lams = np.asarray(grid[s:s + batch], dtype=float)
        zero = lams == 0
        Z = np.outer(logy, lams)  # (y^lam - 1) / lam in place: no n x batch temporaries
        with np.errstate(over="ignore", invalid="ignore"):
            np.expm1(Z, out=Z)
            Z /= np.where(zero, 1.0, lams)
        Z[:, zero] = logy[:, None]
        QZ = q.T @ Z
        zz = np.einsum("ij,ij->j", Z, Z)
        sse = zz - np.einsum("ij,ij->j", QZ, QZ)
        for i in np.flatnonzero(sse < 1e-6 * zz):  # cancellation: the residual itself
            r = Z[:, i] - q @ QZ[:, i]
            sse[i] = r @ r
        out[s:s + batch] = -0.5 * n * np.log(sse / n) + (lams - 1.0) * sum_log
    return out


def _brent_max(f, a: float, b: float, tol: float = 1e-9) -> float:
    """Maximum of a unimodal f on [a, b] by Brent's method: parabolic steps through the
    best three points, golden-section steps when a parabola would not shrink the bracket
    (Brent 1973, ch. 5; scipy.optimize.fminbound's algorithm). About a dozen evaluations
    where golden section alone needs 45 for the same ``tol``.

    Written out because scipy.optimize costs most of a small analysis' start-up time."""
    g = 0.5 * (3.0 - np.sqrt(5.0))
    sqrt_eps = np.sqrt(np.finfo(float).eps)
    x = w = v = a + g * (b - a)
    fx = fw = fv = -f(x)
    d = e = 0.0
    while True:
        m = 0.5 * (a + b)
        tol1 = sqrt_eps * abs(x) + tol / 3.0
        tol2 = 2.0 * tol1
        if abs(x - m) <= tol2 - 0.5 * (b - a):
            return float(x)
        golden = True
        if abs(e) > tol1:  # the parabola through (x, fx), (w, fw), (v, fv)
            r = (x - w) * (fx - fv)
            q = (x - v) * (fx - fw)
            p = (x - v) * q - (x - w) * r
            q = 2.0 * (q - r)
            if q > 0:
                p = -p
            q = abs(q)
            r, e = e, d
            if abs(p) < abs(0.5 * q * r) and q * (a - x) < p < q * (b - x):
                d = p / q
                if (x + d) - a < tol2 or b - (x + d) < tol2:
                    d = tol1 if x < m else -tol1
                golden = False
        if golden:
            e = (b - x) if x < m else (a - x)
            d = g * e
        u = x + (d if abs(d) >= tol1 else (tol1 if d > 0 else -tol1))
        fu = -f(u)
        if fu <= fx:
            if u < x:
                b = x
            else:
                a = x
            v, fv, w, fw, x, fx = w, fw, x, fx, u, fu
        else:
            if u < x:
                a = u
            else:
                b = u
            if fu <= fw or w == x:
                v, fv, w, fw = w, fw, u, fu
            elif fu <= fv or v == x or v == w:
                v, fv = u, fu


def _brent_root(f, a: float, b: float, fa: float, fb: float, tol: float = 1e-9) -> float:
    """The root of f in [a, b] (fa, fb of opposite signs) by Brent's method: inverse
    quadratic or secant steps, bisection when they would not shrink the bracket (Brent
    1973, ch. 4; the algorithm of scipy.optimize.brentq). Converges superlinearly where
    bisection needs log2((b - a) / tol) evaluations."""
    xpre, xcur, fpre, fcur = a, b, fa, fb
    xblk = fblk = spre = scur = 0.0
    for _ in range(200):
        if fpre != 0 and fcur != 0 and (fpre < 0) != (fcur < 0):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = 0.5 * (tol + 4 * np.finfo(float).eps * abs(xcur))
        sbis = 0.5 * (xblk - xcur)
        if fcur == 0 or abs(sbis) < delta:
            break
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # secant
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # inverse quadratic interpolation
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):
                spre, scur = scur, stry
            else:
                spre = scur = sbis
        else:
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        xcur += scur if abs(scur) > delta else (delta if sbis > 0 else -delta)
        fcur = f(xcur)
    return float(xcur)


def boxcox_search(y, X, k: float = 0.0, level: float = 0.95, grid=_GRID, q=None) -> BoxCoxResult:
    """Search lambda for ``y + k`` under the model matrix X (intercept included); ``q``:
    the orthonormal factor of X's QR when the caller has it."""
    yk = np.asarray(y, dtype=float) + k
    if np.any(yk <= 0):
        raise UserError(f"Box-Cox needs a positive response: minimum is {yk.min() - k:g}; "
                        f"add a constant k > {-(yk.min() - k):g}")
    grid = np.asarray(grid, dtype=float)
    if q is None:
        q = np.linalg.qr(np.asarray(X, dtype=float))[0]

    n = yk.size
    logy = np.log(yk)
    sum_log = float(np.sum(logy))

    def llf(lam):
        """boxcox_llf with ln(y + k) computed once (the grid's formula: expm1)."""
        z = logy if lam == 0 else np.expm1(lam * logy) / lam
        return _profile_llf(z, q, lam, sum_log)

    ll = _llf_grid(grid, yk, q)
    # ln SSE of the geometric-mean-scaled transform (Design-Expert's Box-Cox plot axis)
    # equals -2 llf / n + ln n
    ln_sse = -2.0 * ll / n + np.log(n)

    i = int(np.argmax(ll))
    lo_b, hi_b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    lam_best = _brent_max(llf, lo_b, hi_b)
    ll_best = llf(lam_best)
    cut = ll_best - 0.5 * chi2_ppf(level, 1)

    def f(lam):
        return llf(lam) - cut

    # the profile llf is concave in lambda, so each side crosses the cut at most once: the
    # grid brackets the crossing to one step, Brent's method finds it inside that step
    def crossing(side):
        """The lambda on ``side`` (-1 low, +1 high) of lam_best where llf = cut, or the grid's end."""
        pts = np.flatnonzero(grid < lam_best) if side < 0 else np.flatnonzero(grid > lam_best)
        if not pts.size:
            return float(lam_best)
        end = pts[0] if side < 0 else pts[-1]
        f_end = f(grid[end])
        if not f_end < 0:
            return float(grid[end])
        a, fa, b, fb = float(grid[end]), f_end, float(lam_best), ll_best - cut
        outside = pts[ll[pts] < cut]
        if outside.size:  # the grid point nearest lam_best outside the interval, and its neighbour
            far = int(outside[-1] if side < 0 else outside[0])
            near = far + 1 if side < 0 else far - 1
            inner = float(grid[near]) if near in pts else float(lam_best)
            f_far, f_inner = f(grid[far]), f(inner)
            if f_far < 0 <= f_inner:  # (else the grid's llf and llf differ in round-off there)
                a, fa, b, fb = float(grid[far]), f_far, inner, f_inner
        return _brent_root(f, a, b, fa, fb)

    ci_low, ci_high = crossing(-1), crossing(+1)
    # as Design-Expert: the standard power inside the CI nearest the best lambda, else the best
    inside = [(abs(lam - lam_best), name) for lam, name in _STANDARD if ci_low <= lam <= ci_high]
    rec = min(inside)[1] if inside else f"power:{round(lam_best, 2):g}"
    if rec not in ("none",) and k:
        rec = rec + f"+{k:g}"
    return BoxCoxResult(lam_best, ci_low, ci_high, level, k, rec, tuple(grid), tuple(ll), tuple(ln_sse))
