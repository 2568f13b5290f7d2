"""The seed's best and worst DOE designs (Tables 9.6-9.8): inputs and the UVAPED outputs.

Bollapragada 2019 prints, for three designs of its 40 / 25 km/h DOE, the normalized design
variables (Table 9.7), the life years lost (Table 9.6) and the injury metrics of its UVAPED
model (Table 9.8, ``data/validation/seed_table_9_8.csv``). Running the same three designs through pedsafe gives a paired, design-by-
design comparison with the seed's MADYMO model, and a check of the ranking (design 25 best at
both speeds; 34 worst at 40 km/h, 204 worst at 25 km/h).

The variables are read from ``data/validation/seed_table_9_7.csv`` (as printed, two decimals,
so each physical value is known to 0.5 % of its Table 9.1 range); the outputs are transcribed
from the seed (Table 9.6 as a named constant below).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import pandas as pd

from pedsafe.errors import InputError
from pedsafe.vehicle import VehicleDesign

__all__ = ["SEED_DESIGN_FILE", "SEED_METRICS_FILE", "TABLE_9_6", "TABLE_9_8", "TABLE_9_8_UNITS", "WORST_DESIGN",
           "BEST_DESIGN", "seed_designs"]

#: Bundled Table 9.7 file (normalized v1..v21 per design, with role and source columns).
SEED_DESIGN_FILE = "seed_table_9_7.csv"

#: Seed Table 9.6: (LYLC, LYLF, LYLD) in years of the UVAPED DOE, by speed [km/h] and design.
TABLE_9_6 = {
    40.0: {25: (10.9, 3.0, 7.9), 34: (28.0, 24.1, 3.8), 204: (19.9, 12.2, 7.7)},
    25.0: {25: (8.5, 1.7, 6.8), 34: (11.8, 3.9, 7.9), 204: (14.9, 6.6, 8.4)},
}

#: Bundled Table 9.8 file (UVAPED injury metrics per speed, metric and design, with units).
SEED_METRICS_FILE = "seed_table_9_8.csv"


def _table_9_8() -> tuple[dict, dict]:
    path = resources.files("pedsafe") / "data" / "validation" / SEED_METRICS_FILE
    table = pd.read_csv(str(path), comment="#")
    designs = [c for c in table.columns if c.startswith("design_")]
    out: dict[float, dict[str, dict[int, float]]] = {}
    for row in table.itertuples(index=False):
        out.setdefault(float(row.speed_kph), {})[row.metric] = {
            int(c.removeprefix("design_")): float(getattr(row, c)) for c in designs}
    return out, dict(zip(table["metric"], table["unit"], strict=False))


#: Seed Table 9.8: injury metrics of the UVAPED model, by speed [km/h], metric and design
#: (``data/validation/seed_table_9_8.csv``). Units as printed (``TABLE_9_8_UNITS``): Cmax a-p is
#: a deflection in mm; the brain row is labelled "UBrIC" (pedsafe compares its ``UBrIC_CSDM``,
#: the Eq 4.4 predictor).
TABLE_9_8, TABLE_9_8_UNITS = _table_9_8()

#: Table 9.6 footnotes: the best design at both speeds, the worst at each speed [km/h].
BEST_DESIGN = 25
WORST_DESIGN = {40.0: 34, 25.0: 204}

_VARIABLES = tuple(f"v{i}" for i in range(1, 22))


def seed_designs(path=None) -> dict[int, VehicleDesign]:
    """The Table 9.7 designs as :class:`~pedsafe.vehicle.VehicleDesign` objects, by design id.

    Parameters
    ----------
    path : path-like, optional
        A CSV with ``design_id``, ``v1`` .. ``v21`` (normalized, 0-1) columns; default the
        bundled ``data/validation/seed_table_9_7.csv``.

    Returns
    -------
    dict of int to VehicleDesign
        In file order; labels ``"seed design <id>"``.
    """
    p = Path(path) if path is not None else Path(
        str(resources.files("pedsafe") / "data" / "validation" / SEED_DESIGN_FILE))
    if not p.is_file():
        raise InputError("path", str(p), "an existing CSV of normalized designs")
    table = pd.read_csv(p, comment="#")
    missing = [c for c in ("design_id", *_VARIABLES) if c not in table.columns]
    if missing:
        raise InputError(f"{p.name} columns", missing, f"design_id and {_VARIABLES[0]}..v21")
    out = {}
    for _, row in table.iterrows():
        did = int(row["design_id"])
        u = row[list(_VARIABLES)].to_numpy(dtype=float)
        out[did] = VehicleDesign.from_normalized(u, f"seed design {did}")
    return out
