"""Which risk functions feed each of the 17 body regions, and at which AIS levels, per reading.

Sources: seed Table 8.1 (metrics per region), Appendix F Table F.1 (its Metric and IRF columns),
chapter 4 (the printed curves) and the chapter-9 losses (``docs/equations/seed_reading.md``).
Two readings of the seed's Monte Carlo I are available (:data:`READINGS`):

- ``"seed"`` (default): a printed AIS5+ curve feeds its region where Table F.1 holds codes of
  that severity, so brain (Eq 4.4) and neck (Eq 4.8) are assessed at AIS 2-5 (the skull, whose
  F.1 codes stop at AIS 4, stays at 2-4), and the wrist and lumbar spine, which Table F.1 maps
  to an axial force at IRF AIS2 but chapter 4 gives no function for, are assessed with a
  documented substitute (:data:`SUBSTITUTE_FUNCTIONS`). This is the reading under which the
  seed's Tables 9.6, 8.2 and 9.10 follow from its Table 9.8 (``docs/validation/seed_losses.md``).
- ``"table_f1"``: the levels of Table F.1's IRF column only (skull, brain, neck AIS 2-4; the AIS5+
  curves feed no region) and no wrist or lumbar function: those two regions are never assessed.

Rules common to both (``docs/equations/risk.md``):

- ``levels`` are the AIS levels assessed; the top level absorbs the remaining mass (seed section
  8.10 item 4) and, in the loss stage, its Monte Carlo II bin holds every code at or above it.
- AIS1 functions (lacerations, Eq 4.14 AIS1+) enter only with ``ais1=True``: seed section 8.8 and
  Table F.1 ignore AIS1.
- A region with no function is never assessed and is flagged as such.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from ..errors import InputError
from ..regions import REGIONS

__all__ = [
    "RegionSpec",
    "READINGS",
    "DEFAULT_READING",
    "REGION_SPECS",
    "NO_RISK_FUNCTION",
    "SUBSTITUTE_FUNCTIONS",
    "region_specs",
    "no_risk_function",
    "check_reading",
]

#: Readings of the seed's Monte Carlo I levels: the seed's chapter-9 reading, and Table F.1's IRF.
READINGS = ("seed", "table_f1")
#: The reading used when none is named (the one the seed's chapter-9 losses follow from).
DEFAULT_READING = "seed"


@dataclass(frozen=True)
class RegionSpec:
    """The risk functions of one body region.

    Attributes
    ----------
    name : str
        Region (one of :data:`pedsafe.regions.REGIONS`).
    levels : tuple of int
        AIS levels assessed; empty when no function exists.
    functions : tuple of str
        Catalogue ids used at those levels.
    ais1_functions : tuple of str
        AIS1 functions, used only when AIS1 is included.
    source : str
        Seed table rows this mapping follows.
    note : str
        Decision or caveat.
    """

    name: str
    levels: tuple[int, ...]
    functions: tuple[str, ...]
    ais1_functions: tuple[str, ...] = ()
    source: str = "seed Table 8.1, Table F.1"
    note: str = ""


def _lv(prefix: str, levels) -> tuple[str, ...]:
    return tuple(f"{prefix}_ais{k}" for k in levels)


#: Substitute functions of the seed reading for the two regions chapter 4 gives no function for
#: (catalogue ids; ``docs/equations/risk.md``, "Wrist and lumbar spine").
SUBSTITUTE_FUNCTIONS = ("sub_wrist_force_ais2", "sub_lumbar_force_ais2")

_F1 = (2, 3, 4)  # Table F.1 IRF "AIS2-4"
_PRINTED = (2, 3, 4, 5)  # Eq 4.4 / 4.8 print AIS2+ .. AIS5+; F.1 holds brain and neck AIS 5 codes


_SKULL = RegionSpec(
    "skull", _F1,
    _lv("eq4.3_hic15", _F1) + _lv("eq4.3_hic36", _F1) + _lv("eq4.5_ntf", _F1) + _lv("eq4.5_nte", _F1),
    ais1_functions=("eq4.1_scalp_force_ais1",),
    note="Table 8.1 lists HIC36, HIC15 and Nij (tension); F.1 IRF AIS2-4. Eq 4.5 prints an AIS5+ "
         "curve but Table F.1 holds no skull code above AIS 4, so no skull injury of AIS 5 can be "
         "drawn: it feeds no level in either reading. HIC36 >= HIC15, so the HIC36 function "
         "governs when both are given.",
)


def _substitute_ais2(region: str, seed: bool, function: str, note: str, absent: str) -> RegionSpec:
    """A region the seed reading assesses at AIS2 with a labelled substitute ``function``, and
    the Table F.1 reading leaves unassessed (``absent`` says why)."""
    return RegionSpec(region, (2,), (function,), note=note) if seed else RegionSpec(region, (), (), note=absent)


def _specs(reading: str) -> tuple[RegionSpec, ...]:
    seed = reading == "seed"
    head = _PRINTED if seed else _F1
    head_note = ("AIS 2-5: the printed AIS5+ curve and F.1's AIS 5 codes (seed reading)" if seed
                 else "F.1 IRF AIS2-4 (the printed AIS5+ curve unused)")
    wrist = _substitute_ais2(
        "wrist", seed, "sub_wrist_force_ais2",
        "F.1: axial force, IRF AIS2; chapter 4 gives no function: substitute "
        "(Eq 4.10 parameters, axial compression of an upper-limb bone)",
        "no risk function: seed ch. 4 gives none for wrist axial force (never assessed)")
    lumbar = _substitute_ais2(
        "lumbar", seed, "sub_lumbar_force_ais2",
        "F.1: compressive force, IRF AIS2; chapter 4 gives no function: "
        "substitute (Eq 4.19 parameters, axial bone compression)",
        "no risk function: seed ch. 4 gives none for lumbar compression or lateral Cmax "
        "(never assessed)")
    return (
        _SKULL,
        RegionSpec("brain", head, _lv("eq4.4_csdm", head),
                   note=f"predictor UBrIC_CSDM (CSDM estimate); {head_note}"),
        RegionSpec("face", (2,), ("eq4.9_face_force_ais2",), ais1_functions=("eq4.9_face_force_ais1",),
                   note="F.1: face contact force at IRF level 2; Eq 4.9 is the only face function"),
        RegionSpec("neck", head, _lv("eq4.8_nij", head),
                   note=f"{head_note}; Table 8.1's lateral shear force has no risk function in "
                        "the seed and is not used"),
        RegionSpec("shoulder", (2,), ("eq4.10_clavicle_force_ais2",)),
        RegionSpec("upper_arm", (2,), ("eq4.11_humerus_moment_ais2",)),
        RegionSpec("lower_arm", (2,), ("eq4.12_forearm_moment_ais2",)),
        wrist,
        RegionSpec("thorax", (2, 3, 4), _lv("eq4.13_cmax_lateral", (2, 3, 4)) + _lv("eq4.14_cmax_ap", (2, 3, 4)),
                   ais1_functions=("eq4.14_cmax_ap_ais1",), note="F.1: CmaxL or CmaxF, AIS2-4 each"),
        RegionSpec(
            "abdomen", (2, 3, 4),
            _lv("eq4.15_viano_force", (2, 3)) + _lv("eq4.15_walfisch_force", (3, 4))
            + ("eq4.16_vcmax_ais4",) + _lv("eq4.17_vcmaxcmax", (2, 3)),
            note="F.1: VCmax, Force1 (T12, Walfisch) and Force2 (L2, Viano); Table 8.1 adds VCmaxCmax",
        ),
        lumbar,
        RegionSpec("pelvis", (2, 3), _lv("eq4.18_pelvis_force", (2, 3)),
                   note="no AIS4+ function: P(MAIS = 3) stands for MAIS3+ (seed section 8.10 item 4)"),
        RegionSpec("femoral_neck", (3,), ("eq4.19_femoral_neck_force_ais3",)),
        RegionSpec("femoral_shaft", (3,), tuple(f"eq4.20_femur_moment_{s}_ais3" for s in ("proximal", "mid", "distal"))),
        RegionSpec("knee", (2,), ("eq4.22_femoral_condyle_force_ais2", "eq4.23_tibial_plateau_force_ais2",
                                  "eq4.24_knee_bending_angle_ais2"),
                   note="F.1 IRF AIS2 for all knee rows (condyle fracture codes are AIS3 but binned AIS2+)"),
        RegionSpec("tibial_shaft", (2,), tuple(f"eq4.21_tibia_moment_{s}_ais2" for s in ("proximal", "mid", "distal"))),
        RegionSpec("ankle", (2,), ("eq4.25_ankle_ais2",),
                   note="angle and force evaluated per side when both sides are given"),
    )


def check_reading(reading, field: str = "reading") -> str:
    """Return ``reading`` if it is one of :data:`READINGS`, else raise :class:`InputError`."""
    if not isinstance(reading, str) or reading not in READINGS:
        raise InputError(field, reading, "one of: " + ", ".join(READINGS))
    return reading


_BY_READING: dict[str, Mapping[str, RegionSpec]] = {
    r: MappingProxyType({s.name: s for s in _specs(r)}) for r in READINGS
}
for _r, _m in _BY_READING.items():
    assert tuple(_m) == REGIONS, f"region specs ({_r}) must follow pedsafe.regions.REGIONS"


def region_specs(reading: str = DEFAULT_READING) -> Mapping[str, RegionSpec]:
    """Region name -> :class:`RegionSpec` of ``reading``, in :data:`pedsafe.regions.REGIONS` order."""
    return _BY_READING[check_reading(reading)]


def no_risk_function(reading: str = DEFAULT_READING) -> tuple[str, ...]:
    """Regions of ``reading`` without any risk function (never assessed, always flagged)."""
    return tuple(s.name for s in region_specs(reading).values() if not s.functions)


#: Region name -> RegionSpec of the default reading.
REGION_SPECS: Mapping[str, RegionSpec] = region_specs(DEFAULT_READING)

#: Regions of the default reading without a risk function (empty: the seed reading assesses all 17).
NO_RISK_FUNCTION: tuple[str, ...] = no_risk_function(DEFAULT_READING)
