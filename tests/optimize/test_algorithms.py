"""Algorithms on synthetic objectives with known optima: shifted quadratic, a convex pair."""

import numpy as np
import pytest

from pedsafe.errors import InputError
from pedsafe.optimize import Algorithm, DesignProblem, StopOptimization, Termination, minimize

N = 21
#: Optimum of the shifted quadratic, inside the unit box.
CENTRE = np.linspace(0.2, 0.8, N)


def _quadratic(X):
    return ((X - CENTRE) ** 2).sum(axis=1, keepdims=True), np.zeros(len(X), dtype=bool)


def test_cmaes_finds_the_optimum_of_a_shifted_quadratic():
    t = minimize(_quadratic, np.zeros(N), np.ones(N), 1, Algorithm("cmaes"), Termination(max_evaluations=3000, ftol=1e-12), seed=3)
    assert t.complete
    assert np.max(np.abs(t.best_X - CENTRE)) < 1e-3
    assert t.best_F[0] < 1e-6
    assert t.n_evaluations <= 3000 + 20  # overshoot at most one population (4 + 3 ln 21 = 13)


@pytest.mark.parametrize("name, tol", [("ga", 0.05), ("de", 0.05)])
def test_ga_and_de_find_it_to_a_looser_tolerance(name, tol):
    t = minimize(_quadratic, np.zeros(N), np.ones(N), 1, Algorithm(name, pop_size=40), Termination(max_evaluations=3000), seed=1)
    assert np.max(np.abs(t.best_X - CENTRE)) < tol


def test_fixed_variables_and_bounds_through_the_problem():
    """Fix v1 and bound v2 away from the centre: the optimum is the centre projected onto the box."""
    names = DesignProblem().space.names
    p = DesignProblem("LYLC", fixed={names[0]: 0.9}, bounds={names[1]: (0.5, 0.6)})

    def f(Z):
        U = p.to_full(Z)
        assert np.all(U[:, 0] == 0.9)  # fixed stays fixed in every proposal
        assert np.all((U[:, 1] >= 0.5) & (U[:, 1] <= 0.6))  # bounds respected in every proposal
        return _quadratic(U)

    t = minimize(f, p.xl, p.xu, 1, Algorithm("cmaes"), Termination(max_evaluations=3000, ftol=1e-12), seed=0)
    u = p.to_full(t.best_X)
    expected = CENTRE.copy()
    expected[0], expected[1] = 0.9, 0.5  # CENTRE[1] = 0.23 projected onto [0.5, 0.6]
    assert np.max(np.abs(u - expected)) < 2e-3


def test_nsga2_finds_the_front_of_a_convex_pair():
    """f1 = |x - a|^2, f2 = |x - b|^2: the Pareto set is the segment ab and the front is
    sqrt(f1) + sqrt(f2) = |a - b| (hand derivation: on the segment x = a + t (b - a))."""
    a, b = np.full(N, 0.3), np.full(N, 0.7)
    dist = np.linalg.norm(a - b)

    def f(X):
        return np.column_stack([((X - a) ** 2).sum(1), ((X - b) ** 2).sum(1)]), np.zeros(len(X), dtype=bool)

    t = minimize(f, np.zeros(N), np.ones(N), 2, Algorithm("nsga2", pop_size=40), Termination(max_evaluations=4000), seed=2)
    F = t.best_F
    gap = np.sqrt(F[:, 0]) + np.sqrt(F[:, 1]) - dist
    assert len(F) >= 20
    assert np.all(gap >= -1e-9)  # nothing beats the true front
    # measured over seeds 0-3 at 4,000 evaluations: median gap 2.6-4.5 %, max gap 5.4-9.2 % of
    # |a - b|; ends of the front reached to 20-34 % of |a - b| (NSGA-II thins the extremes)
    assert np.median(gap) < 0.05 * dist and np.max(gap) < 0.10 * dist
    assert np.sqrt(F[:, 0].min()) < 0.35 * dist and np.sqrt(F[:, 1].min()) < 0.35 * dist


def test_nsga2_initial_population_is_the_first_generation_and_is_kept_if_better():
    """A warm start: generation 1 evaluates exactly the given rows, and a row already on the
    front of a convex pair (x = a) survives, so the final front reaches f1 = 0."""
    a, b = np.full(N, 0.3), np.full(N, 0.7)

    def f(X):
        return np.column_stack([((X - a) ** 2).sum(1), ((X - b) ** 2).sum(1)]), np.zeros(len(X), dtype=bool)

    rows = np.random.default_rng(0).random((12, N))
    rows[0] = a
    algo = Algorithm("nsga2", initial=rows)
    t = minimize(f, np.zeros(N), np.ones(N), 2, algo, Termination(max_evaluations=60), seed=0)
    first = t.X[t.generation == 1]
    assert first.shape == rows.shape and np.allclose(np.sort(first, axis=0), np.sort(rows, axis=0))
    assert t.best_F[:, 0].min() == pytest.approx(0.0, abs=1e-12)


def test_initial_population_is_checked():
    with pytest.raises(InputError, match="initial"):
        Algorithm("cmaes", initial=np.zeros((5, 3)))
    with pytest.raises(InputError, match="initial"):
        Algorithm("nsga2", initial=np.zeros((3, 3)))
    with pytest.raises(InputError, match="pop_size"):
        Algorithm("nsga2", pop_size=10, initial=np.zeros((5, 3)))
    with pytest.raises(InputError, match="inside the bounds"):
        Algorithm("nsga2", initial=np.full((5, 3), 2.0)).build(np.zeros(3), np.ones(3))
    assert "initial" not in Algorithm("nsga2").to_json_dict()


def test_failed_evaluations_are_never_the_optimum():
    """Points with x0 < 0.5 'fail': the optimum moves to the feasible boundary x0 = 0.5."""
    def f(X):
        F, _ = _quadratic(X)
        return F, X[:, 0] < 0.5

    t = minimize(f, np.zeros(N), np.ones(N), 1, Algorithm("ga", pop_size=40), Termination(max_evaluations=2000), seed=4)
    assert t.best_X[0] >= 0.5 and t.failed.any()
    assert np.all(np.isnan(t.F[t.failed]))


def test_same_seed_same_trace_and_stop_returns_partial():
    term = Termination(max_evaluations=200)
    t1 = minimize(_quadratic, np.zeros(N), np.ones(N), 1, seed=5, termination=term)
    t2 = minimize(_quadratic, np.zeros(N), np.ones(N), 1, seed=5, termination=term)
    np.testing.assert_array_equal(t1.X, t2.X)
    calls = []

    def stopping(X):
        calls.append(len(X))
        if len(calls) > 3:
            raise StopOptimization
        return _quadratic(X)

    t3 = minimize(stopping, np.zeros(N), np.ones(N), 1, seed=5, termination=term)
    assert not t3.complete and t3.n_generations == 3
    np.testing.assert_array_equal(t3.X, t1.X[: t3.n_evaluations])


def test_algorithm_must_match_objectives():
    with pytest.raises(InputError, match="algorithm"):
        minimize(_quadratic, np.zeros(N), np.ones(N), 2, Algorithm("cmaes"))
    with pytest.raises(InputError, match="algorithm"):
        Algorithm("bayes")
    with pytest.raises(InputError, match="max_evaluations"):
        Termination(max_evaluations=0)


def test_global_numpy_rng_is_left_as_it_was():
    """cma seeds numpy's legacy global RNG; minimize restores it."""
    np.random.seed(123)  # noqa: NPY002 - the legacy state under test
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    minimize(_quadratic, np.zeros(N), np.ones(N), 1, Algorithm("cmaes"), Termination(max_evaluations=50), seed=0)
    np.testing.assert_array_equal(np.random.get_state()[1], before)  # noqa: NPY002
