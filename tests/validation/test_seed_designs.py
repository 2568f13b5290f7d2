"""The seed's Table 9.6-9.8 designs: transcription checks against the seed's own arithmetic."""

import math

import numpy as np
import pytest

from pedsafe.errors import InputError
from pedsafe.validation.seed_designs import (
    BEST_DESIGN,
    TABLE_9_6,
    TABLE_9_8,
    WORST_DESIGN,
    seed_designs,
)
from pedsafe.vehicle import design_space


def test_table_9_7_designs_load_in_order_with_printed_values():
    d = seed_designs()
    assert list(d) == [25, 34, 204]
    # v7 bonnet angle of design 25: 0.12 of the 9-19 deg bound (Table 9.1) = 10.2 deg
    assert math.degrees(d[25].bonnet_angle) == pytest.approx(10.2, abs=1e-9)
    # v4 bumper lead of design 25 is printed 0: the Table 9.1 lower bound, 20.5 mm
    assert d[25].values[3] == pytest.approx(design_space().lower[3], abs=1e-12)
    np.testing.assert_allclose(d[204].normalized[[1, 20]], [0.99, 0.94], atol=1e-12)


@pytest.mark.parametrize("speed", [40.0, 25.0])
def test_table_9_6_life_years_add_up_and_match_the_footnoted_best_and_worst(speed):
    rows = TABLE_9_6[speed]
    for lylc, lylf, lyld in rows.values():
        # LYLC = LYLF + LYLD (Eq 8.5), to the printed one decimal (two roundings)
        assert lylc == pytest.approx(lylf + lyld, abs=0.1 + 1e-9)
    assert min(rows, key=lambda k: rows[k][0]) == BEST_DESIGN
    assert max(rows, key=lambda k: rows[k][0]) == WORST_DESIGN[speed]
    assert set(TABLE_9_8[speed]["HIC36"]) == set(rows)


def test_bad_design_file_is_a_named_error(tmp_path):
    p = tmp_path / "d.csv"
    p.write_text("design_id,v1\n1,0.5\n")
    with pytest.raises(InputError, match="columns"):
        seed_designs(p)
    with pytest.raises(InputError, match="path"):
        seed_designs(tmp_path / "missing.csv")
    full = tmp_path / "e.csv"
    full.write_text("design_id," + ",".join(f"v{i}" for i in range(1, 22)) + "\n"
                    "7," + ",".join(["1.2"] + ["0.5"] * 20) + "\n")
    with pytest.raises(InputError, match="bumper_bottom_depth"):
        seed_designs(full)
