"""ISO/TS 13499 (ISO-MME) reader and the channel-code -> pedsafe-name mapping.

An ISO-MME test folder holds ``<test>.mme`` (test data) and ``Channel/<test>.chn``, which lists the
channel files ``Channel/<test>.001``, ``.002``, ... Every file is text: header lines ``Name :value``
(name padded to the colon), and in a channel file the samples follow, one per line. From a channel
header we read ``Channel code``, ``Unit``, ``Time of first sample`` (s), ``Sampling interval`` (s)
and ``Number of samples``. (Field names as in ISO-MME 1.6 files, e.g. the pyisomme test data
``data/tests/ascii/Channel/test.001``; code structure of ISO/TS 13499 RED B 1.6.2.)

A 16-character channel code reads: test object (1), position (1), main location (4), fine
location 1 (2), fine location 2 (2), fine location 3 / dummy type (2), physical dimension (2),
direction (1), filter class (1). E.g. ``11HEAD0000H3ACXP``: vehicle 1, front left, head, -, -,
Hybrid III, acceleration, x, prefiltered. pedsafe maps a code by its main location, fine
locations 1 and 2, dimension and direction (:data:`ISO_MME_MAP`); test object, position, dummy
type and filter class are ignored. Directions ``1``/``2``/``3`` (signs divergent from SAE J211)
are not mapped.

Codes pedsafe does not map are skipped with one :class:`IsoMmeWarning` listing them, or raise
:class:`~pedsafe.errors.InputError` with ``strict=True``.
"""

from __future__ import annotations

import csv
import functools
import io
import math
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..units import si_unit_of, to_si
from .channel import Channel, ChannelSet
from .vocabulary import CHANNELS

__all__ = ["IsoMmeWarning", "IsoMmeRule", "ISO_MME_MAP", "iso_mme_name", "read_iso_mme"]

_CODE_LEN = 16
_NOVALUE = "NOVALUE"
_ISO_SIDES = {"LE": "left", "RI": "right"}
_ISO_AXES = {"X": "x", "Y": "y", "Z": "z"}

# ISO-MME unit spellings -> the symbols of pedsafe.units (same unit, other spelling; no factors here)
_UNIT_SPELLING = {
    "m/s**2": "m/s^2", "m/(s*s)": "m/s^2", "m/s²": "m/s^2", "m/sec^2": "m/s^2",
    "rad/s**2": "rad/s^2", "rad/(s*s)": "rad/s^2", "rad/s²": "rad/s^2",
    "deg/s**2": "deg/s^2", "°/s": "deg/s", "°": "deg", "degree": "deg", "degrees": "deg",
    "kNm": "kN m", "N*mm": "N mm",
}


class IsoMmeWarning(UserWarning):
    """ISO-MME channels were skipped (unmapped code, duplicate, divergent sign) or kept pre-filtered."""


@dataclass(frozen=True)
class IsoMmeRule:
    """One row of the code mapping.

    Attributes
    ----------
    main_location, fine_location_1, fine_location_2, dimension : str
        Code fields that must match (``fine_location_1 == "side"`` matches ``LE``/``RI``).
    directions : str
        Accepted direction letters (subset of ``XYZ``).
    name : str
        pedsafe name template; ``{d}`` is the axis, ``{s}`` the side.
    source : str
        Why this code means this channel.
    """

    main_location: str
    fine_location_1: str
    fine_location_2: str
    dimension: str
    directions: str
    name: str
    source: str


#: Bundled mapping table, one row per rule with its source (sidecar ``iso_mme_map.md``).
_MAP_FILE = "iso_mme_map.csv"

#: The mapping table: ISO-MME code fields -> pedsafe channel name, read from ``data/iso_mme_map.csv``
#: on first use.
ISO_MME_MAP: tuple[IsoMmeRule, ...]


@functools.cache
def _rules() -> tuple[IsoMmeRule, ...]:
    text = resources.files("pedsafe").joinpath("data", _MAP_FILE).read_text(encoding="utf-8")
    return tuple(IsoMmeRule(**row) for row in csv.DictReader(io.StringIO(text)))


def __getattr__(name: str):
    # ISO_MME_MAP is read from the bundled table on first use, so importing the module stays cheap.
    if name == "ISO_MME_MAP":
        return _rules()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# Filter-class letters of unfiltered or prefiltered data (ISO/TS 13499: 0 unfiltered,
# P prefiltered > CFC 1000); preferred when two files map to one channel, because pedsafe applies
# the J211 class itself. A-D are data already filtered at CFC 1000/600/180/60.
_RAW_FILTER_CLASSES = ("0", "P")
_FILTER_CLASS_CFC = {"A": 1000, "B": 600, "C": 180, "D": 60}


def iso_mme_name(code: str) -> str | None:
    """pedsafe channel name for a 16-character ISO-MME channel code, or None if unmapped."""
    code = code.strip().upper()
    if len(code) != _CODE_LEN:
        return None
    main, fl1, fl2, dim, direction = code[2:6], code[6:8], code[8:10], code[12:14], code[14]
    for rule in _rules():
        if (rule.main_location, rule.fine_location_2, rule.dimension) != (main, fl2, dim):
            continue
        if direction not in rule.directions:
            continue
        if rule.fine_location_1 == "side":
            if fl1 not in _ISO_SIDES:
                continue
            side = _ISO_SIDES[fl1]
        elif rule.fine_location_1 != fl1:
            continue
        else:
            side = ""
        return rule.name.format(d=_ISO_AXES[direction], s=side)
    return None


def _decode(path: Path) -> str:
    raw = path.read_bytes()
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")  # ISO-MME files are often ISO-8859-1


def _header_and_data(path: Path) -> tuple[dict[str, str], list[tuple[int, str]]]:
    header: dict[str, str] = {}
    data: list[tuple[int, str]] = []
    for i, line in enumerate(_decode(path).splitlines(), start=1):
        text = line.strip()
        if not text:
            continue
        if not data and ":" in text:
            key, _, value = text.partition(":")
            header.setdefault(key.strip().lower(), value.strip())
        else:
            data.append((i, text))
    return header, data


def _find(folder: Path, pattern_lower: str, what: str) -> Path:
    hits = sorted(p for p in folder.iterdir() if p.name.lower() == pattern_lower)
    if not hits:
        raise InputError(what, str(folder / pattern_lower), f"a file {pattern_lower} (any case) in {folder}")
    return hits[0]


def _number(header: dict[str, str], key: str, path: Path) -> float:
    text = header.get(key.lower())
    where = f"{path.name}: {key}"
    if text is None or text.upper() == _NOVALUE:
        raise InputError(where, text, f"a '{key}' header line with a number")
    try:
        v = float(text)
    except ValueError:
        raise InputError(where, text, "a number") from None
    if not math.isfinite(v):
        raise InputError(where, text, "a finite number")
    return v


def _read_channel_file(path: Path, code_from_chn: str):
    header, data = _header_and_data(path)
    code = (header.get("channel code") or code_from_chn).strip().upper()
    unit_text = header.get("unit")
    if unit_text is None or unit_text.upper() == _NOVALUE:
        raise InputError(f"{path.name}: Unit", unit_text, "a 'Unit' header line")
    unit = _UNIT_SPELLING.get(unit_text, unit_text)
    t0 = _number(header, "Time of first sample", path)
    dt = _number(header, "Sampling interval", path)
    if dt <= 0:
        raise InputError(f"{path.name}: Sampling interval", dt, "a positive interval (s)")
    n_text = _number(header, "Number of samples", path)
    n = int(n_text)
    if n != n_text or n < 2:
        raise InputError(f"{path.name}: Number of samples", n_text, "an integer >= 2")
    if len(data) != n:
        raise InputError(f"{path.name}", f"{len(data)} samples", f"{n} samples (Number of samples)")
    values = np.empty(n)
    for k, (line, text) in enumerate(data):
        try:
            v = float(text)
        except ValueError:
            raise InputError(f"{path.name}, line {line}", text, "a number") from None
        if not math.isfinite(v):
            raise InputError(f"{path.name}, line {line}", text, "a finite number (no NaN or inf)")
        values[k] = v
    return code, unit, t0, dt, values


def read_iso_mme(folder, *, strict: bool = False) -> ChannelSet:
    """Read an ISO/TS 13499 (ISO-MME) test folder.

    Parameters
    ----------
    folder : str or path-like
        Folder holding one ``<test>.mme`` file and a ``Channel`` folder with ``<test>.chn`` and the
        channel files it lists.
    strict : bool
        If True, a channel whose code pedsafe does not map is an :class:`InputError`; if False
        (default) it is skipped and listed in one :class:`IsoMmeWarning`.

    Returns
    -------
    ChannelSet
        The mapped channels in SI units. Where two files map to one pedsafe channel, the
        unfiltered/prefiltered one (filter class ``0`` or ``P``) is kept, else the first listed.

    Raises
    ------
    InputError
        Missing ``.mme``/``.chn``/channel file, a missing or bad header field, a unit of the wrong
        dimension, a sample count that does not match ``Number of samples``, non-numeric or
        non-finite samples; with ``strict``, an unmapped code.
    """
    root = Path(folder)
    if not root.is_dir():
        raise InputError("folder", str(root), "an ISO-MME test folder")
    mmes = sorted(p for p in root.iterdir() if p.is_file() and p.suffix.lower() == ".mme")
    if len(mmes) != 1:
        raise InputError("folder", str(root), f"exactly one .mme file (found {len(mmes)})")
    test = mmes[0].stem
    chan_dirs = [p for p in root.iterdir() if p.is_dir() and p.name.lower() == "channel"]
    if not chan_dirs:
        raise InputError("folder", str(root), "a 'Channel' sub-folder")
    chan_dir = chan_dirs[0]
    chn = _find(chan_dir, f"{test.lower()}.chn", "channel list")
    chn_header, _ = _header_and_data(chn)
    listed: list[tuple[int, str]] = []
    for key, value in chn_header.items():
        if key.startswith("name of channel"):
            num = key.removeprefix("name of channel").strip()
            if not num.isdigit():
                raise InputError(f"{chn.name}: {key}", value, "'Name of channel NNN' with a number NNN")
            code = value.split("/", 1)[0].strip().upper()
            listed.append((int(num), code))
    if not listed:
        raise InputError(chn.name, str(chn), "'Name of channel NNN :CODE' lines")
    if "number of channels" in chn_header:
        n_listed = _number(chn_header, "Number of channels", chn)
        if n_listed != len(listed):
            raise InputError(f"{chn.name}: Number of channels", n_listed,
                             f"the number of 'Name of channel' lines ({len(listed)})")

    notes: list[str] = []
    chosen: dict[str, tuple[str, Channel]] = {}
    for num, code_listed in sorted(listed):
        path = _find(chan_dir, f"{test.lower()}.{num:03d}", "channel file")
        code, unit, t0, dt, values = _read_channel_file(path, code_listed)
        name = iso_mme_name(code)
        if name is None:
            why = ("direction divergent from SAE J211" if len(code) == _CODE_LEN and code[14] in "123"
                   else "no pedsafe channel for this code")
            if strict:
                raise InputError(f"{path.name}: Channel code", code,
                                 "a code pedsafe maps (see docs/channels.md, ISO-MME mapping); "
                                 f"{why}; use strict=False to skip it")
            notes.append(f"{code} ({path.name}: {why})")
            continue
        spec = CHANNELS[name]
        if si_unit_of(unit, field=f"{path.name}: Unit") != spec.unit:
            raise InputError(f"{path.name}: Unit", unit, f"a unit of {spec.unit} for {name} ({code})")
        si_values, si = to_si(values, unit, field=f"{path.name}: Unit")
        time = t0 + dt * np.arange(values.size)
        ch = Channel(name, si, time, si_values)
        if name in chosen:
            kept_code, _ = chosen[name]
            if code[15] in _RAW_FILTER_CLASSES and kept_code[15] not in _RAW_FILTER_CLASSES:
                notes.append(f"{kept_code} (duplicate of {name}; kept unfiltered {code})")
                chosen[name] = (code, ch)
            else:
                notes.append(f"{code} ({path.name}: duplicate of {name}; kept {kept_code})")
            continue
        chosen[name] = (code, ch)
    for name, (code, _) in chosen.items():
        if code[15] in _FILTER_CLASS_CFC:
            notes.append(f"{code} kept as {name} but already filtered at CFC "
                           f"{_FILTER_CLASS_CFC[code[15]]}; pedsafe's criteria filter again")
    if notes:
        warnings.warn(
            f"ISO-MME {root}: " + "; ".join(notes), IsoMmeWarning, stacklevel=2
        )
    return ChannelSet(ch for _, ch in chosen.values())
