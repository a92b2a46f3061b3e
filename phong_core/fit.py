"""Fitted Phong parameters: the Kd, Ks, n (and Ke) that best reproduce observed radiance.

Given samples of a surface lit by one light each (per sample: N.L, the specular base R.V or
N.H, the light's irradiance factor and the observed RGB radiance, e.g. the pixels of a probe
sphere rendered by Blender), find the course's material that reproduces them (slides 3.1-3.2):

    I_c = Ke_c + E_c * ( Kd_c * max(N.L, 0)  +  Ks_c * max(base, 0)^n )      base = R.V or N.H
                                                          └ only where N.L > 0

with E the light's factor in the core's units (Id * att * spot: for the default mapping of
phong_compare.mapping, P / (4 pi^2 d^2) for a point light, E / pi for a sun), so the fitted
values plug into a core scene as they are.

Once n is fixed, Kd and Ks of each channel are a linear least-squares problem with two
non-negative unknowns, solved exactly by an active set of four cases (both free, one at zero,
both at zero). n is found by a search in log n: a coarse grid, then golden-section search in
the best bracket. The error is measured in a perceptual space: each channel's residual is
weighted by the slope of the CIE 1976 lightness function f(Y) = Y^(1/3) (CIE 15:2004) at the
observed value, so that a residual counts as the change of f it causes and a highlight peak
at ten times white does not outweigh the dark side of the sphere; the weights are then
refined once with the secant slope between observation and fit (iteratively reweighted least
squares, so the fit minimizes sum (f(I_fit) - f(I_obs))^2). Ke is the mean radiance of the
unlit samples (N.L < 0) unless given.

Constraints. The unknowns are bounded: Kd, Ks >= 0 always, and by default within OpenGL's
ranges (``RANGES['opengl']``: glMaterial's colours in [0, 1], GL_SHININESS in [0, 128]) so that
a fit can be typed into a course's OpenGL program; ``RANGES['free']`` lifts the upper bounds
(a metal's highlight then takes Ks ~10 with n ~300: closer on the probe, meaningless in
OpenGL). With a box instead of the orthant, the per-channel problem is still solved exactly
(``box2``: the interior solution or the best of the four edges). Two degenerate solutions
are excluded by construction:

- emission standing in for diffuse: estimated from the unlit side, Ke absorbs any radiance
  that does not follow the probe's light (a node setup driven by other lights, a soft
  terminator), and the lit side is then explained by Ke plus a broad specular lobe with
  Kd 0 (measured: Kd 0, Ks 0.31, n 1.93, Ke 0.33 on a diffuse cube). Blender's emission is
  additive, view- and light-independent radiance, exactly the course's Ke, so the probes
  pass the material's own emission (the default mapping's Ke) and the fit does not move it;
  ``degenerate`` flags any Ke above it.
- Kd 0 on a diffuse material: the split between a diffuse term and a broad lobe (small n) is
  ill-conditioned when the data barely tell N.L from (R.V)^n. The fit is regularised toward
  the material's own Kd (``prior``, the default mapping's, which is exact for Blender's
  Lambert lobe): mu * a.a * (Kd - Kd0)^2 per channel, with a.a the diffuse term's own
  weighted sum of squares, so the pull is ``PRIOR_WEIGHT`` (2 %) of what moving the whole
  diffuse term costs: small where the data determine Kd (a bias toward Kd0 of about
  mu / (1 + mu) of the difference, ~2 %; measured up to 1.1 times that where Ks and n take
  up part of the shift), decisive only where they do not. ``degenerate``
  rejects what is left: a diffuse material (Kd0 >= 0.02) fitted with every channel of Kd
  below a tenth of its own.

API:

    Samples(n_dot_l, r_dot_v, n_dot_h, irradiance, observed, weight=None,
            specular_irradiance=None, n_dot_v=None, light=None)      one record of many samples
    Samples.concatenate(list) / Samples.subset(mask)
    fit_phong(samples, specular_model='phong', *, emission=None, n_range=(0.25, 1e5), terminator=0,
              colour_max=None, prior=None, prior_weight=PRIOR_WEIGHT) -> PhongFit
    RANGES['opengl' | 'free'] -> {colour_max, n_range}      keyword arguments of fit_phong
    degenerate(fitted, default) -> reason or None
    fit_diffuse_specular(samples, specular_model, shininess, *, emission=None, terminator=0)
        -> (Kd, Ks, objective)
    nnls2(s_aa, s_ab, s_bb, s_ay, s_by) -> (x_a, x_b)           the 2-unknown non-negative LS
    box2(s_aa, s_ab, s_bb, s_ay, s_by, s_yy, hi_a, hi_b)       the same within [0, hi]
    predict(samples, diffuse, specular, shininess, specular_model='phong', emission=0) -> (N, 3)
    error_stats(samples, predicted, color_space='Linear Rec.709', lit_only=True) -> dict
    perceptual_weight(y) -> (...)                               f'(y), the L* slope
    FitError                                                    degenerate input (a ValueError)

Pure numpy (it also runs inside Blender's Python, vendored with the add-on); CIEDE2000 comes
from ``ciede2000.py``.

References
----------
- CIE 15:2004, Colorimetry, 8.2.1: the lightness function f and its linear segment.
- Lawson, C. L., Hanson, R. J. (1974), Solving Least Squares Problems, ch. 23 (NNLS by an
  active set; with two unknowns every active set can be tried).
- Kiefer, J. (1953), "Sequential minimax search for a maximum", Proc. AMS 4(3): golden-section
  search.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import ciede2000

SPECULAR_MODELS = ("phong", "blinn")
N_RANGE = (0.25, 1.0e5)
# the fit's ranges: OpenGL's (glMaterial: colours in [0, 1], GL_SHININESS in [0, 128]; the search
# in ln n starts at 0.25, as the free one does) and a free fit (non-negative, n up to 1e5)
RANGES = {"opengl": {"colour_max": 1.0, "n_range": (0.25, 128.0)},
          "free": {"colour_max": None, "n_range": N_RANGE}}
DEGENERATE_KD = 0.1  # a fitted Kd below this share of a diffuse material's own Kd is degenerate
DIFFUSE_KD = 0.02  # a material whose mapped Kd reaches this (any channel) is diffuse
GRID_POINTS = 24  # coarse grid in log n over N_RANGE (about 0.25 decades apart)
LOG_TOLERANCE = 1.0e-3  # golden-section search stops at a bracket this narrow in ln n (0.1 %)
UNLIT = -0.05  # N.L below this: unlit for the emission estimate (clear of the terminator)
MIN_LIT = 8
UNDERFLOW = 46.0  # base^n below e^-46 (1e-20) is left out of the sums
INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0
EPSILON = ciede2000.EPSILON
F_SLOPE_LINEAR = 1.0 / (3.0 * (6.0 / 29.0) ** 2)  # f'(t) on the linear segment (7.787)


class FitError(ValueError):
    """The samples cannot determine a fit; the message says why in one line."""


def _vec(x, name, n=None):
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise FitError(f"{name} must be one value per sample (shape (N,)), got shape {a.shape}")
    if n is not None and a.shape[0] != n:
        raise FitError(f"{name} has {a.shape[0]} samples, n_dot_l has {n}")
    return a


def _rgb(x, name, n):
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1 and a.shape == (3,):
        a = np.broadcast_to(a, (n, 3))
    if a.shape != (n, 3):
        raise FitError(f"{name} must be (N, 3) RGB per sample (N = {n}), got shape {a.shape}")
    return np.ascontiguousarray(a)


@dataclass(frozen=True)
class Samples:
    """Radiance samples of one material, each lit by one light (arrays over N samples).

    ``n_dot_l``: cosine between the unit normal and the unit direction to the light (any sign);
    ``r_dot_v``, ``n_dot_h``: the course's and Blinn's specular bases; ``irradiance`` (N, 3):
    the light's factor E = Id * att * spot in the core's units (what multiplies Kd N.L);
    ``specular_irradiance`` (N, 3): Is * att * spot (default: ``irradiance``); ``observed``
    (N, 3): the radiance to reproduce; ``weight`` (N,): a sample's share of the error (pixel
    area, default 1); ``n_dot_v`` and ``light`` (an integer per sample: which light) are for
    diagnostics (rings near the silhouette, one light's pixels)."""

    n_dot_l: np.ndarray
    r_dot_v: np.ndarray
    n_dot_h: np.ndarray
    irradiance: np.ndarray
    observed: np.ndarray
    weight: np.ndarray | None = None
    specular_irradiance: np.ndarray | None = None
    n_dot_v: np.ndarray | None = None
    light: np.ndarray | None = None

    def __post_init__(self):
        n_dot_l = _vec(self.n_dot_l, "n_dot_l")
        n = n_dot_l.shape[0]
        values = {
            "n_dot_l": n_dot_l,
            "r_dot_v": _vec(self.r_dot_v, "r_dot_v", n),
            "n_dot_h": _vec(self.n_dot_h, "n_dot_h", n),
            "irradiance": _rgb(self.irradiance, "irradiance", n),
            "observed": _rgb(self.observed, "observed", n),
            "weight": np.ones(n) if self.weight is None else _vec(self.weight, "weight", n),
        }
        values["specular_irradiance"] = (values["irradiance"] if self.specular_irradiance is None
                                         else _rgb(self.specular_irradiance, "specular_irradiance", n))
        values["n_dot_v"] = None if self.n_dot_v is None else _vec(self.n_dot_v, "n_dot_v", n)
        values["light"] = None if self.light is None else np.asarray(self.light, dtype=np.int64).reshape(n)
        for name in ("n_dot_l", "r_dot_v", "n_dot_h", "irradiance", "observed", "weight", "specular_irradiance"):
            if not np.isfinite(values[name]).all():
                raise FitError(f"{name} has non-finite values")
        if (values["weight"] < 0).any():
            raise FitError("weight has negative values")
        if (values["irradiance"] < 0).any() or (values["specular_irradiance"] < 0).any():
            raise FitError("irradiance has negative values")
        for name, v in values.items():
            object.__setattr__(self, name, v)

    def __len__(self) -> int:
        return int(self.n_dot_l.shape[0])

    def base(self, specular_model: str) -> np.ndarray:
        """The specular base of ``specular_model``: R.V ('phong', the course's) or N.H ('blinn')."""
        if specular_model == "phong":
            return self.r_dot_v
        if specular_model == "blinn":
            return self.n_dot_h
        raise FitError(f"specular model {specular_model!r} is not one of {', '.join(SPECULAR_MODELS)}")

    def subset(self, mask) -> "Samples":
        def pick(v):
            return None if v is None else v[mask]
        return Samples(self.n_dot_l[mask], self.r_dot_v[mask], self.n_dot_h[mask], self.irradiance[mask],
                       self.observed[mask], self.weight[mask], self.specular_irradiance[mask],
                       pick(self.n_dot_v), pick(self.light))

    @staticmethod
    def concatenate(parts) -> "Samples":
        parts = list(parts)
        if not parts:
            raise FitError("no samples to concatenate")

        def cat(name):
            vals = [getattr(p, name) for p in parts]
            return None if any(v is None for v in vals) else np.concatenate(vals)
        return Samples(*(cat(k) for k in ("n_dot_l", "r_dot_v", "n_dot_h", "irradiance", "observed", "weight",
                                           "specular_irradiance", "n_dot_v", "light")))


@dataclass(frozen=True)
class PhongFit:
    """The fitted material: Kd, Ks, Ke per channel and one n, for ``specular_model``."""

    diffuse: tuple
    specular: tuple
    shininess: float
    emission: tuple
    specular_model: str
    objective: float  # the weighted perceptual sum of squares at the fit
    lit_samples: int
    evaluations: int  # objective evaluations of the n search

    def material(self) -> dict:
        """The core's material fields (Ka = Kd, as in the default mapping)."""
        return {"ambient": self.diffuse, "diffuse": self.diffuse, "specular": self.specular,
                "emission": self.emission, "shininess": self.shininess}


# ----------------------------------------------------------------------------- perceptual weights
def lightness_f(y) -> np.ndarray:
    """The CIE 1976 lightness function f(t): t^(1/3) above (6/29)^3, linear below (CIE 15:2004)."""
    t = np.asarray(y, dtype=np.float64)
    return np.where(t > EPSILON, np.cbrt(np.maximum(t, EPSILON)), t * F_SLOPE_LINEAR + 4.0 / 29.0)


def perceptual_weight(y) -> np.ndarray:
    """f'(y): how much the lightness function changes per unit of linear radiance at ``y``."""
    t = np.maximum(np.asarray(y, dtype=np.float64), EPSILON)
    c = np.cbrt(t)
    return np.where(t > EPSILON, 1.0 / (3.0 * c * c), F_SLOPE_LINEAR)


def _secant_weight(y, p) -> np.ndarray:
    """(f(p) - f(y)) / (p - y), the exact slope between observation and prediction."""
    d = p - y
    small = np.abs(d) < 1e-9 * (1.0 + np.abs(y))
    slope = (lightness_f(p) - lightness_f(y)) / np.where(small, 1.0, d)
    return np.where(small, perceptual_weight(0.5 * (y + p)), slope)


# ----------------------------------------------------------------------------- 2-unknown NNLS
def box2(s_aa, s_ab, s_bb, s_ay, s_by, s_yy=None, hi_a=math.inf, hi_b=math.inf):
    """argmin over 0 <= x_a <= hi_a, 0 <= x_b <= hi_b of |x_a a + x_b b - y|^2 given the sums
    a.a, a.b, b.b, a.y, b.y (arrays of any matching shape: one problem per element).

    The objective is a convex quadratic, so its minimum over the box is the unconstrained one
    when that lies inside, else the least of the minima along the box's four edges, each the
    one-dimensional minimizer clipped to its edge (and the corners among them). Every
    candidate is evaluated and the least feasible residual wins (Lawson and Hanson 1974, ch. 23,
    for the lower bounds; the upper bounds add the two edges at hi). ``hi_a``, ``hi_b``:
    upper bounds, ``math.inf`` for none. Returns (x_a, x_b), and the residual |.|^2 too when
    ``s_yy`` is given."""
    s_aa, s_ab, s_bb, s_ay, s_by = (np.asarray(v, dtype=np.float64) for v in (s_aa, s_ab, s_bb, s_ay, s_by))
    tiny = 1e-300
    det = s_aa * s_bb - s_ab * s_ab
    ok = det > 1e-12 * np.maximum(s_aa * s_bb, tiny)
    safe = np.where(ok, det, 1.0)
    xa_free = (s_bb * s_ay - s_ab * s_by) / safe
    xb_free = (s_aa * s_by - s_ab * s_ay) / safe
    free_ok = ok & (xa_free >= 0) & (xb_free >= 0) & (xa_free <= hi_a) & (xb_free <= hi_b)

    def reduction(xa, xb):  # |y|^2 minus the residual of (xa, xb)
        return 2.0 * (xa * s_ay + xb * s_by) - (xa * xa * s_aa + 2.0 * xa * xb * s_ab + xb * xb * s_bb)

    candidates = [(np.where(free_ok, xa_free, 0.0), np.where(free_ok, xb_free, 0.0), free_ok)]
    for fixed in (0.0, hi_a):  # x_a on an edge, x_b its best there
        if math.isfinite(fixed):
            xa = np.full_like(s_aa, fixed)
            candidates.append((xa, np.clip((s_by - s_ab * xa) / np.maximum(s_bb, tiny), 0.0, hi_b), True))
    for fixed in (0.0, hi_b):
        if math.isfinite(fixed):
            xb = np.full_like(s_bb, fixed)
            candidates.append((np.clip((s_ay - s_ab * xb) / np.maximum(s_aa, tiny), 0.0, hi_a), xb, True))
    best_a, best_b, best_r = candidates[0][0], candidates[0][1], np.where(free_ok, reduction(*candidates[0][:2]), -np.inf)
    for xa, xb, feasible in candidates[1:]:
        r = np.where(feasible, reduction(xa, xb), -np.inf)
        better = r > best_r
        best_a, best_b, best_r = np.where(better, xa, best_a), np.where(better, xb, best_b), np.maximum(r, best_r)
    if s_yy is None:
        return best_a, best_b
    return best_a, best_b, np.maximum(np.asarray(s_yy, dtype=np.float64) - best_r, 0.0)


def nnls2(s_aa, s_ab, s_bb, s_ay, s_by, s_yy=None):
    """argmin over x_a, x_b >= 0 of |x_a a + x_b b - y|^2 (``box2`` without upper bounds)."""
    return box2(s_aa, s_ab, s_bb, s_ay, s_by, s_yy)


# ----------------------------------------------------------------------------- the fit
@dataclass
class _Problem:
    """What the n search needs, gathered once. Channel-major (3, L) arrays of the lit samples,
    sorted by descending specular base, so that the S samples with base > 0 come first and,
    for any n, those whose base^n has not underflowed are a prefix."""

    a: np.ndarray  # (3, L) E_d * N.L
    es: np.ndarray  # (3, L) E_s
    y: np.ndarray  # (3, L) observed - Ke
    observed: np.ndarray  # (3, L)
    w: np.ndarray  # (L,) the samples' own weights
    log_s: np.ndarray  # (S,) ln(base), descending
    order: np.ndarray  # (L,) index of each lit sample among all samples
    sums: dict = None
    sums_w2: np.ndarray = None  # the squared weights the sums were made with
    colour_max: float = math.inf  # upper bound of Kd and Ks
    prior: np.ndarray | None = None  # (3,) the Kd the regulariser pulls toward (None: none)
    prior_weight: float = 0.0

    def every(self, step: int) -> "_Problem":
        """Every ``step``-th sample, weighted ``step`` times (the coarse grid's problem)."""
        if step <= 1:
            return self
        pick = slice(0, None, step)
        sub = _Problem(a=self.a[:, pick], es=self.es[:, pick], y=self.y[:, pick], observed=self.observed[:, pick],
                       w=self.w[pick] * step, log_s=self.log_s[pick], order=self.order[pick],
                       colour_max=self.colour_max, prior=self.prior, prior_weight=self.prior_weight)
        if self.sums_w2 is not None:
            _weigh(sub, self.sums_w2[:, pick] * step)
        return sub


def _problem(samples: Samples, specular_model: str, emission, terminator: float = 0.0):
    base = samples.base(specular_model)
    if emission is None:
        unlit = samples.n_dot_l < UNLIT
        if unlit.any():
            w = samples.weight[unlit]
            emission = np.maximum(w @ samples.observed[unlit] / max(float(w.sum()), 1e-300), 0.0)
        else:
            emission = np.zeros(3)
    emission = np.asarray(emission, dtype=np.float64).reshape(3)
    irr = samples.irradiance
    lit = (samples.n_dot_l > terminator) & (samples.weight > 0.0) & (irr[:, 0] + irr[:, 1] + irr[:, 2] > 0.0)
    idx = np.flatnonzero(lit)
    if len(idx) < MIN_LIT:
        raise FitError(f"only {len(idx)} of {len(samples)} samples are lit (N.L > 0 with a light): "
                       f"at least {MIN_LIT} are needed")
    ndl = samples.n_dot_l[idx]
    if float(ndl.max() - ndl.min()) < 1e-3:
        raise FitError("every lit sample has the same N.L: diffuse and specular cannot be told apart")
    b = np.clip(base[idx], 0.0, 1.0)
    order = np.argsort(-b)  # brightest first: base^n of the tail vanishes first
    idx, ndl, b = idx[order], ndl[order], b[order]
    n_spec = int(np.count_nonzero(b > 0.0))
    def gather(x):  # (N, 3) -> (3, L) of the lit samples, contiguous
        return np.ascontiguousarray(np.take(x, idx, axis=0).T)

    observed = gather(samples.observed)
    prob = _Problem(a=gather(samples.irradiance) * ndl, es=gather(samples.specular_irradiance),
                    y=observed - emission[:, None], observed=observed, w=samples.weight[idx],
                    log_s=np.log(b[:n_spec]), order=idx)
    return prob, emission


def _constrained_problem(samples, specular_model, emission, terminator, colour_max, prior, prior_weight):
    """``_problem`` with the bounds and the Kd prior of fit_phong's keyword arguments."""
    cmax = math.inf if colour_max is None else float(colour_max)
    if not cmax > 0.0:
        raise FitError(f"colour_max {colour_max!r} must be positive")
    if emission is not None:
        emission = np.minimum(np.maximum(np.broadcast_to(np.asarray(emission, dtype=np.float64), (3,)), 0.0), cmax)
    prob, ke = _problem(samples, specular_model, emission, terminator)
    ke = np.minimum(ke, cmax)
    prob.y = prob.observed - ke[:, None]
    prob.colour_max = cmax
    if prior is not None:
        prob.prior = np.minimum(np.maximum(np.broadcast_to(np.asarray(prior, dtype=np.float64), (3,)), 0.0), cmax)
        prob.prior_weight = float(prior_weight)
    return prob, ke


def _set_weights(prob: _Problem, w2):
    """Sums of the least-squares problem for squared weights ``w2`` (3, L)."""
    a, y, es, S = prob.a, prob.y, prob.es, len(prob.log_s)
    wa, wes = w2 * a, w2[:, :S] * es[:, :S]
    prob.sums = {"aa": np.einsum("cl,cl->c", wa, a), "ay": np.einsum("cl,cl->c", wa, y),
                 "yy": np.einsum("cl,cl->c", w2 * y, y),
                 # (3, S) rows: each sum over samples is one matrix-vector product with base^n
                 "A_ab": wes * a[:, :S], "A_by": wes * y[:, :S], "A_bb": wes * es[:, :S]}


def _perceptual_w2(prob: _Problem, predicted=None):
    """Squared weights: f' at the observation, or the secant slope to a prediction (3, L)."""
    slope = perceptual_weight(prob.observed) if predicted is None else _secant_weight(prob.observed, predicted)
    return prob.w * slope * slope


def _solve(prob: _Problem, ns):
    """(Kd, Ks, objective) for each n in ``ns`` (K,): (K, 3), (K, 3), (K,)."""
    ns = np.atleast_1d(np.asarray(ns, dtype=np.float64))
    s = prob.sums
    s_ab, s_bb, s_by = (np.empty((len(ns), 3)) for _ in range(3))
    # -log_s ascends: for each n only the samples with base^n above e^-UNDERFLOW count
    ends = np.searchsorted(-prob.log_s, UNDERFLOW / np.maximum(ns, 1e-300), side="right")
    for k, (n, m) in enumerate(zip(ns, ends)):  # one n at a time: thin matrix products are slow in BLAS
        q = np.exp(n * prob.log_s[:m])  # (m,) base^n
        s_ab[k], s_by[k], s_bb[k] = s["A_ab"][:, :m] @ q, s["A_by"][:, :m] @ q, s["A_bb"][:, :m] @ (q * q)
    s_aa, s_ay, s_yy = s["aa"], s["ay"], s["yy"]
    if prob.prior is not None and prob.prior_weight > 0.0:
        # the regulariser mu * a.a * (Kd - Kd0)^2 per channel: one more term of the sums
        lam = prob.prior_weight * s_aa
        s_aa, s_ay, s_yy = s_aa + lam, s_ay + lam * prob.prior, s_yy + lam * prob.prior * prob.prior
    kd, ks, res = box2(s_aa[None], s_ab, s_bb, s_ay[None], s_by, s_yy[None], prob.colour_max, prob.colour_max)
    return kd, ks, res.sum(-1)


def _objective(prob: _Problem, log_n: float) -> float:
    return float(_solve(prob, [math.exp(log_n)])[2][0])


def _brent(f, a: float, b: float, x: float, fx: float, tol: float, max_iter: int = 60):
    """Minimum of ``f`` in [a, b] from the point x (f(x) = fx): Brent's method, parabolic
    steps through the three best points with golden-section steps as the fallback (Brent 1973,
    Algorithms for Minimization without Derivatives, ch. 5). Returns (x, f(x), evaluations)."""
    golden = 1.0 - INV_PHI
    w = v = x
    fw = fv = fx
    d = e = 0.0
    evaluations = 0
    for _ in range(max_iter):
        m = 0.5 * (a + b)
        if abs(x - m) <= 2.0 * tol - 0.5 * (b - a):
            break
        parabolic = False
        if abs(e) > tol:
            r = (x - w) * (fx - fv)
            q = (x - v) * (fx - fw)
            p = (x - v) * q - (x - w) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            e_prev, e = e, d
            if abs(p) < abs(0.5 * q * e_prev) and q * (a - x) < p < q * (b - x):
                d = p / q
                if (x + d) - a < 2.0 * tol or b - (x + d) < 2.0 * tol:
                    d = tol if x < m else -tol
                parabolic = True
        if not parabolic:
            e = (a - x) if x >= m else (b - x)
            d = golden * e
        u = x + (d if abs(d) >= tol else math.copysign(tol, d))
        fu = f(u)
        evaluations += 1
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
    return x, fx, evaluations


PRIOR_WEIGHT = 0.02  # the Kd regulariser's weight, relative to the diffuse term's own sum a.a
GRID_SAMPLES = 4000  # the coarse grid only brackets the minimum: a subsample of this size


def _search(prob: _Problem, lo: float, hi: float, grid: int):
    """The n in [lo, hi] with the least objective: a grid in ln n (on a subsample), then Brent's
    method in the best grid interval on every sample. Returns (n, evaluations)."""
    logs = np.linspace(math.log(lo), math.log(hi), grid)
    coarse = prob.every(max(1, prob.a.shape[1] // GRID_SAMPLES))
    _, _, obj = _solve(coarse, np.exp(logs))
    k = int(np.argmin(obj))
    a, b = logs[max(k - 1, 0)], logs[min(k + 1, grid - 1)]
    x = logs[k]
    x, _fx, more = _brent(lambda t: _objective(prob, t), a, b, x, _objective(prob, x), LOG_TOLERANCE)
    return math.exp(x), grid + 1 + more


def _weigh(prob: _Problem, w2):
    prob.sums_w2 = w2
    _set_weights(prob, w2)


def fit_phong(samples: Samples, specular_model: str = "phong", *, emission=None, n_range=N_RANGE,
              reweight: int = 1, terminator: float = 0.0, colour_max=None, prior=None,
              prior_weight: float = PRIOR_WEIGHT) -> PhongFit:
    """The Kd, Ks (per channel), n and Ke that best reproduce ``samples`` (module docstring).

    ``emission``: Ke if known (e.g. 0, or the material's own emission: what the probes pass);
    None estimates it from the unlit samples (N.L < -0.05), 0 when there are none.
    ``n_range``: where n is searched. ``colour_max``: the upper bound of Kd, Ks and Ke (None:
    none; ``RANGES['opengl']`` gives 1 with n in [0.25, 128]). ``prior``: a Kd (3,) the fit is
    regularised toward with weight ``prior_weight`` (the module docstring's "Constraints").
    ``reweight``: refinements of the perceptual weights at the fit (secant slopes of f between
    observation and fit). ``terminator``: samples with N.L at or below it are left out of the
    fit (a renderer that softens the terminator, like EEVEE, would otherwise pull the fit
    toward it)."""
    if specular_model not in SPECULAR_MODELS:
        raise FitError(f"specular model {specular_model!r} is not one of {', '.join(SPECULAR_MODELS)}")
    lo, hi = (float(v) for v in n_range)
    if not (0.0 < lo < hi and math.isfinite(hi)):
        raise FitError(f"n_range {n_range!r} must be 0 < low < high")
    prob, ke = _constrained_problem(samples, specular_model, emission, terminator, colour_max, prior, prior_weight)
    _weigh(prob, _perceptual_w2(prob))
    n, evaluations = _search(prob, lo, hi, GRID_POINTS)
    for _ in range(int(reweight)):
        kd, ks, _ = _solve(prob, [n])
        _weigh(prob, _perceptual_w2(prob, _predict_lit(prob, kd[0], ks[0], n) + ke[:, None]))
        span = 0.35  # ln n either side of the current n (a factor of 1.4)
        x = math.log(n)
        x, _fx, more = _brent(lambda t: _objective(prob, t), max(math.log(lo), x - span), min(math.log(hi), x + span),
                              x, _objective(prob, x), LOG_TOLERANCE)
        n, evaluations = math.exp(x), evaluations + 1 + more
    kd, ks, obj = _solve(prob, [n])
    return PhongFit(diffuse=tuple(float(v) for v in kd[0]), specular=tuple(float(v) for v in ks[0]),
                    shininess=float(n), emission=tuple(float(v) for v in ke), specular_model=specular_model,
                    objective=float(obj[0]), lit_samples=int(prob.a.shape[1]), evaluations=evaluations)


def degenerate(fitted, default) -> str | None:
    """Why ``fitted`` (a PhongFit or its ``material()`` dict) is a degenerate solution of a
    material whose default mapping is ``default`` (a dict), or None: the material is diffuse
    (its own Kd reaches DIFFUSE_KD in a channel) and the fit drops the diffuse term (every
    channel of Kd below DEGENERATE_KD of the material's largest), or the fit's Ke exceeds the
    material's own emission (emission standing in for light the fit could not explain)."""
    values = fitted.material() if isinstance(fitted, PhongFit) else fitted
    kd, kd0 = np.asarray(values["diffuse"], dtype=np.float64), np.asarray(default["diffuse"], dtype=np.float64)
    if kd0.max() >= DIFFUSE_KD and kd.max() < DEGENERATE_KD * kd0.max():
        return (f"Kd ({', '.join(f'{v:.3g}' for v in kd)}) drops the diffuse term of a diffuse material "
                f"(its own Kd {kd0.max():.3g})")
    ke, ke0 = np.asarray(values["emission"], dtype=np.float64), np.asarray(default.get("emission", (0, 0, 0)))
    if (ke > ke0 + 1e-3).any():
        return (f"Ke ({', '.join(f'{v:.3g}' for v in ke)}) exceeds the material's own emission "
                f"({', '.join(f'{v:.3g}' for v in ke0)})")
    return None


def _predict_lit(prob: _Problem, kd, ks, n):
    """(3, L) Kd E_d N.L + Ks E_s base^n of the problem's samples."""
    spec = np.zeros(prob.a.shape[1])
    spec[:len(prob.log_s)] = np.exp(n * prob.log_s)
    return prob.a * kd[:, None] + prob.es * spec * ks[:, None]


def fit_diffuse_specular(samples: Samples, specular_model: str, shininess: float, *, emission=None,
                         weights="perceptual", terminator: float = 0.0, colour_max=None, prior=None,
                         prior_weight: float = PRIOR_WEIGHT, n_range=None):
    """Kd and Ks (per channel) for a given n: (Kd, Ks, objective). ``weights``: 'perceptual'
    (f' at the observed value, then refined once at the fit) or 'linear' (plain least squares).
    ``colour_max``, ``prior``, ``prior_weight`` as for ``fit_phong``; ``n_range`` is accepted
    (and ignored: n is given) so that the keyword arguments of a fit_phong call fit here too."""
    prob, ke = _constrained_problem(samples, specular_model, emission, terminator, colour_max, prior, prior_weight)
    if weights == "linear":
        _weigh(prob, np.broadcast_to(prob.w, prob.a.shape).copy())
    else:
        _weigh(prob, _perceptual_w2(prob))
        kd, ks, _ = _solve(prob, [shininess])
        _weigh(prob, _perceptual_w2(prob, _predict_lit(prob, kd[0], ks[0], shininess) + ke[:, None]))
    kd, ks, obj = _solve(prob, [shininess])
    return tuple(float(v) for v in kd[0]), tuple(float(v) for v in ks[0]), float(obj[0])


# ----------------------------------------------------------------------------- evaluation
def predict(samples: Samples, diffuse, specular, shininess, specular_model: str = "phong", emission=0.0):
    """(N, 3) radiance of the course's equation for each sample (the module docstring's I)."""
    kd, ks = np.asarray(diffuse, dtype=np.float64), np.asarray(specular, dtype=np.float64)
    ke = np.broadcast_to(np.asarray(emission, dtype=np.float64), (3,))
    ndl = samples.n_dot_l
    base = np.clip(samples.base(specular_model), 0.0, 1.0)
    s = np.where(ndl > 0.0, base ** float(shininess), 0.0)
    return (ke + samples.irradiance * kd * np.maximum(ndl, 0.0)[:, None]
            + samples.specular_irradiance * ks * s[:, None])


def error_stats(samples: Samples, predicted, color_space: str = "Linear Rec.709", lit_only: bool = True,
                mask=None) -> dict:
    """CIEDE2000 between ``predicted`` and the observed radiance: mean, p95, max, samples.

    ``lit_only``: over samples with N.L > 0 only (the unlit side shows emission alone, where
    any fit agrees); ``mask`` restricts further (a ring near the silhouette, one light)."""
    keep = np.ones(len(samples), dtype=bool) if mask is None else np.asarray(mask, dtype=bool).copy()
    if lit_only:
        keep &= samples.n_dot_l > 0.0
    if not keep.any():
        return {"mean": 0.0, "p95": 0.0, "max": 0.0, "samples": 0}
    de = ciede2000.delta_e2000_rgb(np.asarray(predicted)[keep], samples.observed[keep], color_space)
    return {"mean": float(de.mean()), "p95": float(np.percentile(de, 95.0)), "max": float(de.max()),
            "samples": int(keep.sum())}
