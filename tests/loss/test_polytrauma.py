"""NISS, P(death) (seed Eq 8.2), WBFCI (Eq 5.3) and life years lost (Eq 8.3-8.5)."""

import math

import numpy as np
import pytest

from pedsafe.errors import InputError
from pedsafe.loss.polytrauma import (
    MEREDITH_INTERCEPT,
    MEREDITH_SLOPE,
    life_years_lost,
    niss,
    probability_of_death,
    wbfci,
)

# Seed Table D.3 (CIREN cases): case id -> (NISS, WBFCI, p(fatality) from NISS).
TABLE_D3 = {
    33: (19, 100.0, 0.05),
    64: (6, 100.0, 0.02),
    32: (17, 100.0, 0.04),
    8: (7, 92.9, 0.02),
    23: (34, 87.0, 0.17),
    6: (17, 86.9, 0.04),
    58: (29, 82.2, 0.12),
    16: (12, 80.7, 0.03),
    27: (59, 74.9, 0.68),
    17: (66, 60.0, 0.80),
}

# Seed Table D.4: per-dimension worst FCI of each case (eating, excretory, sexual, ambulation,
# hand & arm, bend & lift, vision, hearing, speech, cognitive), printed as integers.
TABLE_D4 = {
    33: [100, 100, 100, 100, 100, 100, 100, 100, 100, 100],
    64: [100, 100, 100, 100, 100, 100, 100, 100, 100, 100],
    32: [100, 100, 100, 100, 100, 100, 100, 100, 100, 100],
    8: [100, 100, 100, 93, 100, 100, 100, 100, 100, 100],
    23: [100, 100, 100, 100, 100, 100, 100, 100, 100, 87],
    6: [100, 100, 100, 93, 100, 93, 100, 100, 100, 100],
    58: [100, 100, 100, 93, 100, 100, 100, 100, 100, 87],
    16: [100, 100, 100, 85, 100, 93, 100, 100, 100, 100],
    27: [100, 100, 89, 85, 100, 93, 100, 100, 100, 100],
    17: [68, 68, 79, 73, 60, 78, 100, 97, 70, 60],
}


# --------------------------------------------------------------------------- P(death), Eq 8.2


@pytest.mark.parametrize("case", sorted(TABLE_D3))
def test_table_d3_probability_of_fatality(case):
    # The printed p(fatality) has 2 decimals. 8 of 10 rows round exactly; NISS 6 (0.01499) and
    # NISS 66 (0.8051) miss round-half by < 1e-4, consistent with coefficients printed to 4
    # digits. The printed slope 0.934 would give >= 0.70 for every row.
    n, _, printed = TABLE_D3[case]
    assert abs(probability_of_death(n) - printed) < 0.0051


def test_table_d3_rows_that_round_exactly():
    exact = [c for c, (n, _, pr) in TABLE_D3.items() if round(probability_of_death(n), 2) == pr]
    assert sorted(exact) == sorted(set(TABLE_D3) - {64, 17})


def test_probability_of_death_is_one_half_at_intercept_over_slope():
    assert probability_of_death(MEREDITH_INTERCEPT / MEREDITH_SLOPE) == pytest.approx(0.5, abs=1e-12)


def test_probability_of_death_closed_form_vectorized():
    x = np.array([0.0, 25.0, 75.0])
    expected = 1.0 / (1.0 + np.exp(4.746 - 0.0934 * x))
    np.testing.assert_allclose(probability_of_death(x), expected, rtol=1e-14)
    assert probability_of_death(75) == pytest.approx(1 / (1 + math.exp(-2.259)), abs=1e-12)  # AIS 6


@pytest.mark.parametrize("bad", [-1.0, 75.5, math.nan, math.inf])
def test_probability_of_death_rejects_out_of_range(bad):
    with pytest.raises(InputError, match="niss"):
        probability_of_death(bad)


# --------------------------------------------------------------------------- NISS (Osler 1997)


def test_niss_three_most_severe_regardless_of_region():
    # Osler's worked example: three AIS 3 abdominal injuries and an AIS 4 -> 16 + 9 + 9 = 34
    assert niss([3, 3, 3, 4]) == 34
    assert niss([2, 1]) == 5  # fewer than three injuries: padded with 0
    assert niss([]) == 0
    assert niss([5, 5, 5, 5]) == 75


def test_niss_any_ais6_is_75():
    assert niss([6, 1, 0]) == 75
    assert niss([[6], [1]]).tolist() == [75, 1]


def test_niss_vectorized_over_pedestrians():
    sev = np.array([[0, 2, 3, 0, 1], [4, 4, 4, 4, 4], [1, 1, 1, 1, 1]])
    assert niss(sev).tolist() == [4 + 9 + 1, 48, 3]


@pytest.mark.parametrize("bad", [[7], [-1], [2.5]])
def test_niss_rejects_non_ais(bad):
    with pytest.raises(InputError, match="severities"):
        niss(bad)


# --------------------------------------------------------------------------- WBFCI, Eq 5.3


@pytest.mark.parametrize("case", sorted(TABLE_D4))
def test_table_d3_wbfci_from_table_d4(case):
    # D.4 is printed as integers: Eq 5.3 is increasing in every FCI_d, so the D.3 value must lie
    # between Eq 5.3 at D.4 - 0.5 and at D.4 + 0.5 (impaired dimensions), allowing D.3's own 0.05.
    row = np.array(TABLE_D4[case], dtype=float)
    impaired = row < 100
    lo = wbfci(np.where(impaired, np.maximum(row - 0.5, 60), row))
    hi = wbfci(np.where(impaired, np.minimum(row + 0.5, 100), row))
    printed = TABLE_D3[case][1]
    assert lo - 0.05 <= printed <= hi + 0.05
    assert wbfci(row) == pytest.approx(printed, abs=0.35)


def test_wbfci_case_6_unrounded_and_exact_cases():
    # Case 6 with the unrounded ambulation / bend & lift levels 92.7 and 92.9 (research note §6)
    row = [100, 100, 100, 92.7, 100, 92.9, 100, 100, 100, 100]
    assert wbfci(row) == pytest.approx(86.9, abs=0.005)
    assert wbfci(TABLE_D4[17]) == 60.0  # a dimension at 60 zeroes the product
    assert wbfci(TABLE_D4[33]) == 100.0
    # one impaired dimension: WBFCI equals it
    assert wbfci([100] * 9 + [87]) == pytest.approx(87.0, abs=1e-12)


def test_wbfci_minimum_over_injuries_first():
    # case 6 as two separate injuries (tibia: ambulation 93; spine: bend & lift 93)
    injuries = np.full((2, 10), 100.0)
    injuries[0, 3] = 93
    injuries[1, 5] = 93
    assert wbfci(injuries, injury_axis=0) == pytest.approx(60 + 40 * (33 / 40) ** 2, abs=1e-12)
    # without the minimum the rows are two pedestrians
    np.testing.assert_allclose(wbfci(injuries), [93.0, 93.0])
    # two injuries in the same dimension: the worst counts, not a product
    same = np.full((2, 10), 100.0)
    same[0, 3], same[1, 3] = 93, 85
    assert wbfci(same, injury_axis=0) == pytest.approx(85.0, abs=1e-12)


@pytest.mark.parametrize("bad", [[59.0] + [100.0] * 9, [101.0] + [100.0] * 9, [100.0] * 9])
def test_wbfci_rejects_out_of_range(bad):
    with pytest.raises(InputError, match="fci"):
        wbfci(bad)


def test_wbfci_rejects_injury_axis_on_dimensions():
    with pytest.raises(InputError, match="injury_axis"):
        wbfci(np.full((2, 10), 100.0), injury_axis=-1)


# --------------------------------------------------------------------------- LYL, Eq 8.3-8.5


def test_life_years_lost_closed_form():
    lyl = life_years_lost(0.2, 80.0, 34.0)
    assert lyl.LYLF == pytest.approx(34 * 0.2)
    assert lyl.LYLD == pytest.approx(34 * 0.8 * 0.2)
    assert lyl.LYLC == pytest.approx(6.8 + 5.44)


def test_life_years_lost_broadcasts():
    lylf, lyld, lylc = life_years_lost(np.array([0.0, 1.0]), np.array([[60.0], [100.0]]), 10.0)
    np.testing.assert_allclose(lylf, [[0, 10], [0, 10]])
    np.testing.assert_allclose(lyld, [[4, 0], [0, 0]])
    np.testing.assert_allclose(lylc, lylf + lyld)


@pytest.mark.parametrize(
    ("args", "field"),
    [((1.1, 80, 30), "p_death"), ((-0.1, 80, 30), "p_death"), ((0.1, 50, 30), "wbfci"), ((0.1, 80, -1), "remaining_years")],
)
def test_life_years_lost_validation(args, field):
    with pytest.raises(InputError, match=field):
        life_years_lost(*args)
