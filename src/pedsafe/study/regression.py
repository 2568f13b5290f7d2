"""Stepwise linear regression with two-way interactions, emulating MATLAB ``stepwiselm`` defaults.

Seed §9.3 fitted LYLC to the normalized design variables with MATLAB's ``stepwiselm`` (Tables
9.4 / 9.5). :func:`stepwise_lm` follows the documented defaults of that function:

- starting model ``'constant'`` (intercept only), which is also the smallest model kept;
- upper model ``'interactions'``: intercept, every linear term and every product of two distinct
  predictors (no squares);
- criterion ``'sse'``: the p-value of the F statistic for the change in the residual sum of
  squares between the models with and without the term; ``PEnter = 0.05``, ``PRemove = 0.10``;
- the step rule: while some available term not in the model has p < PEnter, add the one with the
  smallest p; then, if some term in the model has p > PRemove, remove the one with the largest p
  and go back to adding; else stop;
- hierarchy: an interaction is available only when both of its linear terms are in the model,
  and a linear term is not removed while an interaction containing it is.

Sources: MathWorks documentation of ``stepwiselm`` and ``LinearModel.step`` (algorithm, the
'sse' criterion, the hierarchy rule, and the Hald cement example that the tests reproduce step
by step); MathWorks answer 53196 (T. Lane: the default upper bound gives all pairwise
interactions). The selection is computed with numpy (QR projections); the final model is fitted
with ``statsmodels`` OLS, whose estimates, SEs, t statistics, p-values and 95 % CIs are reported.

With ``PEnter = 0.05`` and many candidate terms (21 predictors give 231), false entries are
expected: each null candidate has a 5 % chance per step. That is a property of the MATLAB
defaults, not of this code; use a smaller ``penter`` to control it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from ..errors import InputError

__all__ = ["PENTER", "PREMOVE", "Step", "StepwiseResult", "stepwise_lm"]

#: Default entrance tolerance of ``stepwiselm`` with criterion 'sse' (MathWorks documentation).
PENTER = 0.05
#: Default exit tolerance of ``stepwiselm`` with criterion 'sse' (MathWorks documentation).
PREMOVE = 0.10
#: Relative size below which a candidate column is taken as collinear with the model (not added).
_COLLINEAR_TOL = 1e-10

Term = tuple[int, ...]


@dataclass(frozen=True)
class Step:
    """One step of the selection.

    ``action`` is "add" or "remove"; ``fstat`` and ``pvalue`` are the F test (1 and ``df2``
    degrees of freedom) between the models with and without ``term``; ``df2`` is the residual
    degrees of freedom of the larger of the two.
    """

    action: str
    term: str
    fstat: float
    pvalue: float
    df2: int


@dataclass(frozen=True)
class StepwiseResult:
    """A fitted stepwise model.

    Attributes
    ----------
    terms : tuple of str
        Terms of the final model (excluding the intercept) in MATLAB naming: ``"v1"``,
        ``"v1:v3"``; linear terms first, then interactions, each in predictor order.
    history : tuple of Step
        Every add / remove in order.
    coefficients : pandas.DataFrame
        Index ``(Intercept)`` and the terms; columns ``estimate, se, tstat, pvalue, ci_low,
        ci_high`` (95 % CI), from statsmodels OLS.
    n : int
        Observations.
    df_resid : int
        Residual degrees of freedom.
    rmse, r_squared, adj_r_squared : float
        Fit statistics of the final model.
    penter, premove : float
        The tolerances used.
    upper : str
        "interactions" or "linear".
    """

    terms: tuple[str, ...]
    history: tuple[Step, ...]
    coefficients: pd.DataFrame
    n: int
    df_resid: int
    rmse: float
    r_squared: float
    adj_r_squared: float
    penter: float
    premove: float
    upper: str

    def history_frame(self) -> pd.DataFrame:
        """The steps as a DataFrame (``step, action, term, fstat, pvalue, df2``)."""
        return pd.DataFrame(
            [dict(step=i + 1, action=s.action, term=s.term, fstat=s.fstat, pvalue=s.pvalue, df2=s.df2)
             for i, s in enumerate(self.history)],
            columns=["step", "action", "term", "fstat", "pvalue", "df2"],
        )


def _name(term: Term, names: list[str]) -> str:
    return ":".join(names[i] for i in term)


def _column(term: Term, x: np.ndarray) -> np.ndarray:
    col = x[:, term[0]].copy()
    for i in term[1:]:
        col = col * x[:, i]
    return col


def _design(model: list[Term], x: np.ndarray) -> np.ndarray:
    cols = [np.ones(x.shape[0])] + [_column(t, x) for t in model]
    return np.column_stack(cols)


def _available(model: list[Term], upper: list[Term]) -> list[Term]:
    inside = set(model)
    out = []
    for t in upper:
        if t in inside:
            continue
        if len(t) > 1 and not all((i,) in inside for i in t):
            continue
        out.append(t)
    return out


def _removable(model: list[Term]) -> list[Term]:
    out = []
    for t in model:
        if len(t) == 1 and any(len(o) > 1 and t[0] in o for o in model):
            continue
        out.append(t)
    return out


def _add_pvalues(model: list[Term], cands: list[Term], x: np.ndarray, y: np.ndarray):
    """F and p of adding each candidate to the model (one df each), vectorized with QR."""
    a = _design(model, x)
    n = y.size
    q, _ = np.linalg.qr(a)
    r = y - q @ (q.T @ y)
    sse0 = float(r @ r)
    z = np.column_stack([_column(t, x) for t in cands])
    zp = z - q @ (q.T @ z)
    zz = np.einsum("ij,ij->j", zp, zp)
    scale = np.einsum("ij,ij->j", z, z)
    ok = zz > _COLLINEAR_TOL * np.maximum(scale, 1.0)
    df2 = n - a.shape[1] - 1
    f = np.full(len(cands), np.nan)
    p = np.ones(len(cands))
    if df2 < 1:
        return f, p, df2
    gain = np.where(ok, (zp.T @ r) ** 2 / np.where(ok, zz, 1.0), 0.0)
    sse1 = np.maximum(sse0 - gain, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(ok, gain / (sse1 / df2), np.nan)
    f = np.where(ok & (sse1 <= 0) & (gain > 0), np.inf, f)
    p = np.where(ok, stats.f.sf(np.nan_to_num(f, nan=0.0, posinf=np.inf), 1, df2), 1.0)
    return f, p, df2


def _remove_pvalues(model: list[Term], cands: list[Term], x: np.ndarray, y: np.ndarray):
    """F (= t^2) and p of removing each candidate term from the model."""
    a = _design(model, x)
    n, k = a.shape
    df = n - k
    if df < 1:
        return np.full(len(cands), np.nan), np.zeros(len(cands)), df
    beta, *_ = np.linalg.lstsq(a, y, rcond=None)
    resid = y - a @ beta
    s2 = float(resid @ resid) / df
    cov = s2 * np.linalg.pinv(a.T @ a)
    idx = np.array([1 + model.index(t) for t in cands])
    with np.errstate(divide="ignore", invalid="ignore"):
        f = beta[idx] ** 2 / np.diag(cov)[idx]
    f = np.where(np.isfinite(f), f, np.inf)
    return f, stats.f.sf(f, 1, df), df


def stepwise_lm(
    x: pd.DataFrame,
    y,
    *,
    penter: float = PENTER,
    premove: float = PREMOVE,
    upper: str = "interactions",
    max_steps: int | None = None,
) -> StepwiseResult:
    """Stepwise linear regression from the constant model, as MATLAB ``stepwiselm`` by default.

    Parameters
    ----------
    x : pandas.DataFrame
        Predictors, one column each (the study passes the normalized design variables named
        ``v1..v21``); column names name the terms.
    y : array_like, shape (n,)
        Response (e.g. LYLC in years).
    penter, premove : float
        Entrance and exit tolerances on the F-test p-value (``premove > penter`` as MATLAB
        requires, which also prevents a term being added and removed in turn).
    upper : {"interactions", "linear"}
        Largest model: all linear terms and pairwise products (MATLAB default), or linear only.
    max_steps : int, optional
        Stop after this many steps (MATLAB 'NSteps'; default: no limit, guarded at 10 x the
        number of candidate terms).

    Returns
    -------
    StepwiseResult
    """
    if not isinstance(x, pd.DataFrame) or x.shape[1] == 0:
        raise InputError("x", type(x).__name__, "a pandas DataFrame with at least one predictor column")
    names = [str(c) for c in x.columns]
    if len(set(names)) != len(names):
        raise InputError("x columns", names, "distinct column names")
    xa = x.to_numpy(dtype=float)
    ya = np.asarray(y, dtype=float).ravel()
    if ya.size != xa.shape[0]:
        raise InputError("y", ya.size, f"{xa.shape[0]} values, one per row of x")
    if not (np.all(np.isfinite(xa)) and np.all(np.isfinite(ya))):
        raise InputError("x, y", "NaN or inf", "finite numbers (drop failed runs first)")
    if ya.size < 3:
        raise InputError("n", ya.size, "at least 3 observations")
    if not (0.0 < penter < 1.0 and 0.0 < premove < 1.0 and premove >= penter):
        raise InputError("penter, premove", (penter, premove), "0 < penter <= premove < 1")
    if upper not in ("interactions", "linear"):
        raise InputError("upper", upper, "one of: interactions, linear")
    p = xa.shape[1]
    upper_terms: list[Term] = [(i,) for i in range(p)]
    if upper == "interactions":
        upper_terms += [(i, j) for i in range(p) for j in range(i + 1, p)]
    limit = 10 * len(upper_terms) if max_steps is None else int(max_steps)

    model: list[Term] = []
    history: list[Step] = []
    while len(history) < limit:
        cands = _available(model, upper_terms)
        if cands:
            f, pv, df2 = _add_pvalues(model, cands, xa, ya)
            best = int(np.argmin(pv))
            if pv[best] < penter:
                model.append(cands[best])
                history.append(Step("add", _name(cands[best], names), float(f[best]), float(pv[best]), int(df2)))
                continue
        rem = _removable(model)
        if rem:
            f, pv, df = _remove_pvalues(model, rem, xa, ya)
            worst = int(np.argmax(pv))
            if pv[worst] > premove:
                model.remove(rem[worst])
                history.append(Step("remove", _name(rem[worst], names), float(f[worst]), float(pv[worst]), int(df)))
                continue
        break

    model.sort(key=lambda t: (len(t), t))
    return _final_fit(model, names, xa, ya, tuple(history), penter, premove, upper)


def _final_fit(model, names, xa, ya, history, penter, premove, upper) -> StepwiseResult:
    import statsmodels.api as sm

    labels = ["(Intercept)"] + [_name(t, names) for t in model]
    a = pd.DataFrame(_design(model, xa), columns=labels)
    fit = sm.OLS(ya, a).fit()
    ci = fit.conf_int(alpha=0.05)
    coef = pd.DataFrame({
        "estimate": fit.params, "se": fit.bse, "tstat": fit.tvalues, "pvalue": fit.pvalues,
        "ci_low": ci[0], "ci_high": ci[1],
    })
    coef.index.name = "term"
    df_resid = int(round(fit.df_resid))
    rmse = float(np.sqrt(fit.ssr / df_resid)) if df_resid > 0 else np.nan
    r2 = float(fit.rsquared) if model else 0.0
    adj = float(fit.rsquared_adj) if model else 0.0
    return StepwiseResult(
        terms=tuple(labels[1:]), history=history, coefficients=coef, n=int(ya.size), df_resid=df_resid,
        rmse=rmse, r_squared=r2, adj_r_squared=adj, penter=float(penter), premove=float(premove), upper=upper,
    )
