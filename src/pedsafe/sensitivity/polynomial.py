"""Closed-form Sobol' indices of a quadratic polynomial of independent uniform inputs.

With ``t ~ U(-1/2, 1/2)``: ``V_i = b_i^2 / 12 + c_i^2 / 180`` and ``V_ij = d_ij^2 / 144``
(orthonormal Legendre expansion, ``docs/sensitivity.md``). Used by the response surfaces of
:mod:`pedsafe.sensitivity.surrogate` and by :func:`pedsafe.sensitivity.sobol.compare_with_regression`
(the indices of the study's stepwise regression polynomial).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from ..errors import InputError

__all__ = ["centred_indices", "polynomial_indices"]


def centred_indices(b, q, names: Sequence[str], fixed: Mapping[str, float] | None = None) -> pd.DataFrame:
    """Closed-form Sobol' indices of ``sum_i b_i t_i + sum_{i<=j} q_ij t_i t_j``, ``t_i ~ U(-1/2, 1/2)``.

    Variables in ``fixed`` (name -> normalized value ``u``) are held there; their terms with a
    free variable become linear in it. Returns a DataFrame indexed by the free variables, columns
    ``S1, ST`` (NaN when the polynomial is constant).
    """
    b = np.asarray(b, dtype=float).copy()
    q = np.triu(np.asarray(q, dtype=float))
    names = list(names)
    fixed = dict(fixed or {})
    free = [i for i, n in enumerate(names) if n not in fixed]
    for n, u0 in fixed.items():
        k = names.index(n)
        t0 = float(u0) - 0.5
        for i in free:  # d_ik t_i t0 is linear in t_i
            b[i] += (q[i, k] + q[k, i]) * t0
    bf = b[free]
    qf = q[np.ix_(free, free)]
    vi = bf**2 / 12.0 + np.diag(qf) ** 2 / 180.0
    off = np.triu(qf, k=1)
    vij = off**2 / 144.0
    v = float(vi.sum() + vij.sum())
    inter = vij.sum(axis=0) + vij.sum(axis=1)
    fnames = [names[i] for i in free]
    if v <= 0.0:
        return pd.DataFrame({"S1": np.nan, "ST": np.nan}, index=pd.Index(fnames, name="variable"))
    return pd.DataFrame({"S1": vi / v, "ST": (vi + inter) / v}, index=pd.Index(fnames, name="variable"))


def polynomial_indices(linear, quadratic, names: Sequence[str]) -> pd.DataFrame:
    """Closed-form Sobol' indices of ``sum_i a_i u_i + sum_{i<=j} A_ij u_i u_j``, ``u_i ~ U(0, 1)``.

    Parameters
    ----------
    linear : array_like (d,)
        Coefficients ``a_i`` of the raw (not centred) normalized variables.
    quadratic : array_like (d, d)
        ``A_ij`` for i <= j (the lower triangle is ignored).
    names : sequence of str

    Returns
    -------
    pandas.DataFrame
        Index ``names``; columns ``S1, ST`` (NaN when the polynomial is constant).

    Notes
    -----
    With ``u = t + 1/2`` the linear coefficient in ``t`` is ``a_i + A_ii + (1/2) sum_{j != i}
    A_ij``; the quadratic ones are unchanged.
    """
    a = np.asarray(linear, dtype=float)
    q = np.triu(np.asarray(quadratic, dtype=float))
    if q.shape != (a.size, a.size) or len(names) != a.size:
        raise InputError("quadratic", q.shape, f"({a.size}, {a.size}) with {a.size} names")
    off = q - np.diag(np.diag(q))
    b = a + np.diag(q) + 0.5 * (off.sum(axis=0) + off.sum(axis=1))
    return centred_indices(b, q, names)
