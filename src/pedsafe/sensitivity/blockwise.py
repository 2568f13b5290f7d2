"""Direct Sobol' indices of the losses and key metrics, with failed runs dropped block by block.

The direct route of ``docs/validation/sensitivity.md`` (``scripts/sensitivity_report.py``): one
Saltelli sample of the 21 normalized design variables (:func:`direct_sample`), every row run at
25 and 40 km/h, the per-speed outputs combined into the analyzed outputs (:data:`OUTPUTS`,
:func:`direct_outputs`: the exposure-weighted losses and the 40 km/h key metrics), and the
indices computed on the base rows whose runs all succeeded (:func:`blockwise_analyze`).
:func:`needed_n` says how many base rows a narrower interval would take; :func:`doe_outputs`
reads the same outputs from a DOE study (the surrogate's and the regression's data,
:mod:`pedsafe.sensitivity.crosscheck`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from ..study import open_study
from ..study.analysis import EXPOSURE_WEIGHTS
from .sobol import (
    CONF_LEVEL,
    SobolResult,
    SobolSample,
    analyze,
    design_problem,
    sample,
    study_outputs,
)

__all__ = [
    "METRIC_SPEED_KPH",
    "LOSSES",
    "KEY_METRICS",
    "OUTPUTS",
    "OUTPUT_UNITS",
    "direct_sample",
    "direct_outputs",
    "blockwise_analyze",
    "needed_n",
    "doe_outputs",
]

#: The impact speed of the key metrics, km/h (seed Table 9.8 reports them at 40 km/h).
METRIC_SPEED_KPH = 40.0
#: The three losses of seed §9.1.
LOSSES = ("LYLC", "LYLF", "LYLD")
#: The key metrics of the global sensitivity analysis (HIC, UBrIC, femur / tibia moments, knee angle; moments as the
#: maximum over positions and sides).
KEY_METRICS = ("HIC15", "UBrIC_CSDM", "femur_moment_max", "tibia_moment_max", "knee_bending_angle")
#: The outputs analyzed: exposure-weighted losses, then LYLC and the key metrics at 40 km/h.
OUTPUTS = tuple(f"{m}_weighted" for m in LOSSES) + tuple(f"{m}_40kph" for m in ("LYLC", *KEY_METRICS))
#: Units of the outputs (SI; life years lost in years).
OUTPUT_UNITS = {"LYLC": "y", "LYLF": "y", "LYLD": "y", "HIC15": "1 (HIC, g^2.5 s)", "UBrIC_CSDM": "1",
                "femur_moment_max": "N m", "tibia_moment_max": "N m", "knee_bending_angle": "rad"}


def direct_sample(n_base: int, seed: int) -> tuple[SobolSample, np.random.Generator]:
    """The Saltelli sample of the direct route and the generator that then seeds its bootstrap.

    Parameters
    ----------
    n_base : int
        Base rows N (a power of 2); the sample has N (D + 2) rows, D = 21.
    seed : int
        Seed of the one generator that draws the sample and, after it, the bootstrap.

    Returns
    -------
    sample : SobolSample
        Over :func:`pedsafe.sensitivity.design_problem`, first and total order only.
    rng : numpy.random.Generator
        The generator after drawing the sample (pass it to :func:`blockwise_analyze`).
    """
    rng = np.random.default_rng(seed)
    return sample(design_problem(), n_base, seed=rng), rng


def direct_outputs(per_speed: dict[float, pd.DataFrame]) -> pd.DataFrame:
    """The :data:`OUTPUTS` from the per-speed outputs of the same rows.

    Parameters
    ----------
    per_speed : dict of float to pandas.DataFrame
        Speed (km/h) -> one row per design with columns :data:`LOSSES` (years) at every speed of
        :data:`pedsafe.study.analysis.EXPOSURE_WEIGHTS`, and the :data:`KEY_METRICS` (SI) at
        :data:`METRIC_SPEED_KPH`; rows aligned across speeds, NaN where a run failed.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`OUTPUTS`: the exposure-weighted losses ``sum_s w_s L_s / sum_s w_s``
        (years; seed §9.3 weights, normalized) and the 40 km/h columns; NaN where any run of
        the row failed.
    """
    frame = {}
    wsum = float(sum(EXPOSURE_WEIGHTS.values()))
    for m in LOSSES:
        frame[f"{m}_weighted"] = sum(float(w) / wsum * per_speed[float(s)][m].to_numpy(float)
                                     for s, w in EXPOSURE_WEIGHTS.items())  # fmt: skip
    y40 = per_speed[METRIC_SPEED_KPH]
    for m in ("LYLC", *KEY_METRICS):
        frame[f"{m}_40kph"] = y40[m].to_numpy(float)
    return pd.DataFrame(frame)


def blockwise_analyze(smp: SobolSample, y: pd.DataFrame, *, seed, num_resamples: int) -> tuple[SobolResult, dict[str, int]]:
    """Sobol' indices of each column of ``y``, dropping the base rows with a non-finite value.

    Saltelli's estimators are means over the N base rows (each the block A_j, A_B^(1..D)_j, B_j
    of D + 2 consecutive rows of the sample), so leaving a whole block out keeps them valid on
    the remaining rows (conditioned on the run succeeding).

    Parameters
    ----------
    smp : SobolSample
        The sample the outputs were evaluated on.
    y : pandas.DataFrame
        One column per output, ``smp.n_rows`` rows in sample order.
    seed : int or numpy.random.Generator
        Bootstrap seed; one generator is used for all outputs in column order.
    num_resamples : int
        Bootstrap resamples of the intervals.

    Returns
    -------
    result : SobolResult
        Indices of the outputs with at least 2 complete base rows (``n_base``: the planned N).
    kept : dict of str to int
        Output -> base rows kept; an output with fewer than 2 gets no indices.
    """
    rng = np.random.default_rng(seed) if not isinstance(seed, np.random.Generator) else seed
    d = len(smp.problem.free)
    step = 2 * d + 2 if smp.calc_second_order else d + 2
    parts, kept, constant = [], {}, []
    for name in y.columns:
        v = y[name].to_numpy(float).reshape(smp.n_base, step)
        ok = np.isfinite(v).all(axis=1)
        kept[name] = int(ok.sum())
        if ok.sum() < 2:
            continue
        rows = np.repeat(ok, step)
        sub = SobolSample(smp.problem, smp.x[rows], int(ok.sum()), smp.calc_second_order, smp.seed)
        res = analyze(sub, pd.DataFrame({name: v[ok].ravel()}), seed=rng, num_resamples=num_resamples)
        parts.append(res.indices)
        constant += list(res.constant_outputs)
    cols = ["output", "variable", "S1", "S1_conf", "ST", "ST_conf"]
    indices = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=cols)
    return SobolResult(indices, None, smp.n_base, smp.n_rows, CONF_LEVEL, num_resamples, "direct", tuple(constant)), kept


def needed_n(half_width: float, n_now: int, target: float) -> int:
    """Base sample size at which a measured interval half-width shrinks to ``target``.

    Parameters
    ----------
    half_width : float
        Half-width measured at ``n_now`` base rows.
    n_now : int
        Base rows of that measurement.
    target : float
        Wanted half-width.

    Returns
    -------
    int
        The next power of 2 (at least 2) of ``n_now (half_width / target)^2`` (the interval
        scales as 1 / sqrt(N)); ``n_now`` where ``half_width`` is not a positive number.
    """
    if not (math.isfinite(half_width) and half_width > 0):
        return n_now
    n = n_now * (half_width / target) ** 2
    return int(2 ** math.ceil(math.log2(max(n, 2.0))))


def doe_outputs(path: Path, *, field: str = "study") -> tuple[pd.DataFrame, pd.DataFrame]:
    """Normalized designs and the :data:`OUTPUTS` of a study with runs at 25 and 40 km/h.

    Parameters
    ----------
    path : path-like
        The study directory (``pedsafe study run``).
    field : str, optional
        The name the error gives the study when it lacks a weighted speed (e.g. a command-line
        option).

    Returns
    -------
    u : pandas.DataFrame
        Normalized design variables in [0, 1], one row per design (index: design id).
    y : pandas.DataFrame
        The :data:`OUTPUTS` of :func:`direct_outputs`, same index; NaN where a run failed.

    Raises
    ------
    InputError
        If the study has no runs at one of the speeds of
        :data:`pedsafe.study.analysis.EXPOSURE_WEIGHTS`.
    """
    st = open_study(path)
    try:
        speeds = set(st.config.speeds_kph)
    finally:
        st.close()
    need = {float(s) for s in EXPOSURE_WEIGHTS}
    if not need <= speeds:
        raise InputError(field, str(path), "a study with runs at " + " and ".join(f"{s:g}" for s in sorted(need)) + " km/h")
    per_speed, u = {}, None
    for s in sorted(need):
        u, per_speed[s] = study_outputs(path, s, LOSSES + (KEY_METRICS if s == METRIC_SPEED_KPH else ()))
    y = direct_outputs({s: f.reset_index(drop=True) for s, f in per_speed.items()})
    y.index = u.index
    return u, y
