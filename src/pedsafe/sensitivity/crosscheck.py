"""Cross-checks of the direct Sobol' indices: per-output surrogates and the stepwise regression.

The second and third parts of ``docs/validation/sensitivity.md``
(``scripts/sensitivity_report.py``), on the DOE study's designs and outputs
(:func:`pedsafe.sensitivity.blockwise.doe_outputs`):

- :func:`fit_surrogates` fits a ridge quadratic response surface per output on the designs where
  that output is finite; :func:`external_check` scores it on designs it never saw (the direct
  Saltelli rows); :func:`surrogate_indices` computes Sobol' indices on the surfaces that pass
  :data:`pedsafe.sensitivity.MIN_CV_R2` and lists the refused ones.
- :func:`regressions` fits the study's stepwise regression (MATLAB ``stepwiselm`` defaults)
  per output; :func:`standardized_slopes` reads its slope at the centre of the box;
  :func:`comparisons` sets Sobol' indices beside it (:func:`pedsafe.sensitivity.compare_with_regression`
  plus the slope) and :func:`agreement` summarizes one comparison (:class:`Agreement`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

from ..study.analysis import variable_symbols
from ..study.regression import StepwiseResult, stepwise_lm
from ..vehicle import design_space
from .sobol import SobolResult, compare_with_regression, design_problem
from .surrogate import DEFAULT_FOLDS, MIN_CV_R2, Surrogate, fit_surrogate, surrogate_sobol

__all__ = [
    "fit_surrogates",
    "external_check",
    "surrogate_indices",
    "Regression",
    "regressions",
    "standardized_slopes",
    "comparisons",
    "Agreement",
    "agreement",
]


def fit_surrogates(u: pd.DataFrame, y: pd.DataFrame, seed: int) -> Surrogate:
    """A ridge quadratic response surface per output, each on the designs where it is finite.

    Parameters
    ----------
    u : pandas.DataFrame
        Normalized designs in [0, 1], one column per variable.
    y : pandas.DataFrame
        Outputs, same rows (NaN where a run failed).
    seed : int
        Seed of the cross-validation folds (the same for every output).

    Returns
    -------
    Surrogate
        One surface per output fitted with nested 5-fold CV
        (:func:`pedsafe.sensitivity.fit_surrogate`); none for an output with fewer than
        2 x 5 finite designs or constant over them (its CV R^2 would be 1 by convention).
    """
    surfaces = {}
    for name in y.columns:
        keep = y[name].notna().to_numpy()
        if keep.sum() < 2 * DEFAULT_FOLDS or np.ptp(y.loc[keep, name].to_numpy(float)) == 0:
            continue
        s = fit_surrogate(u[keep], y.loc[keep, [name]], degree="quadratic", seed=seed)
        surfaces[name] = s.surfaces[name]
    n = int(len(u))
    return Surrogate(surfaces, tuple(u.columns), f"quadratic response surface (ridge, nested {DEFAULT_FOLDS}-fold CV) on the {n}-design DOE")


def external_check(sur: Surrogate, x: np.ndarray, y: pd.DataFrame) -> pd.DataFrame:
    """Surrogate predictions at designs not in its fit, against the simulator's outputs there.

    Parameters
    ----------
    sur : Surrogate
        The fitted surfaces.
    x : numpy.ndarray
        Normalized designs, shape (n, D) (e.g. the direct Saltelli rows).
    y : pandas.DataFrame
        The simulator's outputs at ``x`` (NaN where a run failed).

    Returns
    -------
    pandas.DataFrame
        Columns ``output, n, r2, rmse``: finite rows, R^2 = 1 - SSE / SST over them (NaN where
        SST = 0 or fewer than 3 rows) and the root mean square error (the output's unit).
    """
    rows = []
    for name in sur.outputs:
        obs = y[name].to_numpy(float)
        ok = np.isfinite(obs)
        if ok.sum() < 3:
            rows.append(dict(output=name, n=int(ok.sum()), r2=np.nan, rmse=np.nan))
            continue
        pred = sur.surfaces[name].predict(x[ok])
        sse = float(((obs[ok] - pred) ** 2).sum())
        sst = float(((obs[ok] - obs[ok].mean()) ** 2).sum())
        rows.append(dict(output=name, n=int(ok.sum()), r2=1.0 - sse / sst if sst > 0 else np.nan,
                         rmse=math.sqrt(sse / ok.sum())))  # fmt: skip
    return pd.DataFrame(rows, columns=["output", "n", "r2", "rmse"])


def surrogate_indices(sur: Surrogate, n_base: int, *, seed, num_resamples: int
                      ) -> tuple[SobolResult | None, list[str], dict[str, float]]:
    """Sobol' indices on the surrogates whose CV R^2 reaches :data:`pedsafe.sensitivity.MIN_CV_R2`.

    Parameters
    ----------
    sur : Surrogate
        The fitted surfaces.
    n_base : int
        Base rows of the Saltelli sample drawn on the surfaces (a power of 2).
    seed : int or numpy.random.Generator
        Seed of that sample and its bootstrap.
    num_resamples : int
        Bootstrap resamples of the intervals.

    Returns
    -------
    result : SobolResult or None
        Indices of the accepted outputs (None if none passed).
    accepted : list of str
        The outputs that passed.
    refused : dict of str to float
        Refused output -> its CV R^2.
    """
    accepted = [k for k in sur.outputs if sur.surfaces[k].cv.r2 >= MIN_CV_R2]
    refused = {k: sur.surfaces[k].cv.r2 for k in sur.outputs if k not in accepted}
    if not accepted:
        return None, [], refused
    res = surrogate_sobol(sur, design_problem(), n_base, seed=seed, outputs=accepted, num_resamples=num_resamples)
    return res, accepted, refused


class Regression(NamedTuple):
    """The stepwise regression of one output and the spreads its standardized slopes need."""

    #: The fitted model (:func:`pedsafe.study.regression.stepwise_lm`) on v1..v21.
    result: StepwiseResult
    #: Sample standard deviation of the output over the designs fitted (its unit).
    sd_y: float
    #: Sample standard deviation of each normalized variable over those designs, Table 9.1 order.
    sd_u: np.ndarray


def regressions(u: pd.DataFrame, y: pd.DataFrame) -> dict[str, Regression]:
    """The study's stepwise regression of each output on the DOE (MATLAB ``stepwiselm`` defaults).

    Parameters
    ----------
    u : pandas.DataFrame
        Normalized designs, columns the design variable names.
    y : pandas.DataFrame
        Outputs, same rows (NaN where a run failed).

    Returns
    -------
    dict of str to Regression
        Output -> its regression on the normalized variables named v1..v21 (as the study report
        names them), fitted on the designs where the output is finite; outputs with fewer than 3
        such designs are left out.
    """
    sym = variable_symbols()
    out = {}
    for name in y.columns:
        keep = y[name].notna().to_numpy()
        if keep.sum() < 3:
            continue
        x = pd.DataFrame(u.loc[keep, list(sym)].to_numpy(float), columns=list(sym.values()))
        yy = y.loc[keep, name].to_numpy(float)
        out[name] = Regression(stepwise_lm(x, yy), float(np.std(yy, ddof=1)), x.std(ddof=1).to_numpy())
    return out


def standardized_slopes(reg, sd_y: float, sd_u: np.ndarray) -> pd.Series:
    """Standardized slope of each variable at the centre of the box.

    ``b_i sd(u_i) / sd(y)``, where ``b_i = a_i + (1/2) sum_j A_ij`` is the regression
    polynomial's derivative at u = 1/2 (``a_i`` the linear, ``A_ij`` the interaction
    coefficients).

    Parameters
    ----------
    reg : StepwiseResult
        A regression on v1..v21 (its ``coefficients["estimate"]``, terms ``vi`` and ``vi:vj``).
    sd_y : float
        Standard deviation of the output (its unit).
    sd_u : numpy.ndarray
        Standard deviation of each normalized variable, Table 9.1 order.

    Returns
    -------
    pandas.Series
        Dimensionless slopes indexed by variable name (Table 9.1 order); 0 for a variable not
        in the model, NaN for all if ``sd_y`` is 0.
    """
    sp = design_space()
    names = [v.name for v in sp.variables]
    index = {v.symbol: i for i, v in enumerate(sp.variables)}
    b = np.zeros(len(names))
    for term, est in reg.coefficients["estimate"].items():
        if term == "(Intercept)":
            continue
        parts = [index[p] for p in str(term).split(":")]
        if len(parts) == 1:
            b[parts[0]] += est
        else:
            for p in parts:
                b[p] += 0.5 * est
    return pd.Series(b * sd_u / sd_y if sd_y > 0 else np.nan, index=names)


def comparisons(result: SobolResult | None, regs: dict[str, Regression]) -> dict[str, pd.DataFrame]:
    """Sobol' indices beside the regression, per output.

    Parameters
    ----------
    result : SobolResult or None
        Indices (direct or on a surrogate); None gives no comparisons.
    regs : dict of str to Regression
        From :func:`regressions`.

    Returns
    -------
    dict of str to pandas.DataFrame
        Output -> :func:`pedsafe.sensitivity.compare_with_regression` of it with the column
        ``regression_slope_std`` (:func:`standardized_slopes`) added, for every output of
        ``result`` with a regression and non-constant indices.
    """
    out = {}
    if result is None:
        return out
    for name in result.outputs:
        if name not in regs or name in result.constant_outputs:
            continue
        reg, sd_y, sd_u = regs[name]
        cmp = compare_with_regression(result, name, reg)
        cmp["regression_slope_std"] = standardized_slopes(reg, sd_y, sd_u).reindex(cmp.index)
        out[name] = cmp
    return out


@dataclass(frozen=True)
class Agreement:
    """Summary of one comparison of Sobol' indices with the regression (:func:`agreement`)."""

    #: Variables influential by the Sobol' rule (ST - half-width > the threshold), table order.
    sobol: list[str]
    #: Variables in the regression model.
    regression: list[str]
    #: Variables in both lists.
    both: list[str]
    #: Variables on which the two agree (both influential or neither).
    agree: int
    #: Variables influential by neither.
    neither: int
    #: Variables compared.
    n: int
    #: Spearman correlation of the Sobol' ST with the regression polynomial's ST (NaN if the
    #: latter is constant).
    spearman: float
    #: The variable of largest Sobol' ST.
    top_sobol: str
    #: The variable of largest regression ST, ``"none"`` if the model has no variable.
    top_regression: str


def agreement(cmp: pd.DataFrame) -> Agreement:
    """Summarize one comparison of :func:`comparisons`.

    Parameters
    ----------
    cmp : pandas.DataFrame
        One value of :func:`comparisons` (index: variable names).

    Returns
    -------
    Agreement
        Influential sets, agreement counts and the Spearman correlation of the two total indices.
    """
    sob = list(cmp.index[cmp["sobol_influential"]])
    reg = list(cmp.index[cmp["regression_influential"]])
    rho = spearmanr(cmp["ST"], cmp["regression_ST"]).statistic if cmp["regression_ST"].std() > 0 else np.nan
    neither = int((~cmp["sobol_influential"] & ~cmp["regression_influential"]).sum())
    return Agreement(sobol=sob, regression=reg, both=[v for v in sob if v in reg], agree=int(cmp["agree"].sum()),
                     neither=neither, n=len(cmp), spearman=float(rho), top_sobol=cmp["ST"].idxmax(),
                     top_regression=cmp["regression_ST"].idxmax() if cmp["regression_ST"].max() > 0 else "none")
