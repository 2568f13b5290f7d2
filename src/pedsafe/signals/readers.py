"""Readers: time histories from files into a :class:`ChannelSet` in SI units.

``read_csv`` reads the pedsafe CSV format (``docs/channels.md``): a first column ``time`` (s) or
``time[UNIT]``, then one column ``NAME[UNIT]`` per channel. ``read_iso_mme`` (in
:mod:`pedsafe.signals.isomme`) reads ISO/TS 13499 folders. ``read_channels`` picks one by the path.

Units are converted to SI here and only here, with :func:`pedsafe.units.to_si`; a unit must convert
to the SI unit the vocabulary gives for the channel.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..storage import check_memory
from ..units import known_units, si_unit_of, to_si
from .channel import Channel, ChannelSet
from .isomme import read_iso_mme
from .vocabulary import channel_spec

__all__ = ["read_csv", "read_iso_mme", "read_channels", "check_unit"]

_COLUMN = re.compile(r"^\s*([A-Za-z0-9_]+)\s*\[([^\[\]]*)\]\s*$")
_TIME_NAMES = ("time",)


def _units_for(si: str) -> str:
    return ", ".join(u for u in known_units() if si_unit_of(u) == si)


def check_unit(name: str, unit: str, *, field: str) -> str:
    """Check that ``unit`` converts to the vocabulary's SI unit of channel ``name``.

    Returns the SI unit. Raises :class:`InputError` naming ``field`` for an unknown unit or one of
    another dimension (e.g. ``N`` for an acceleration).
    """
    spec = channel_spec(name)
    si = si_unit_of(unit, field=field)
    if si != spec.unit:
        raise InputError(
            field, unit, f"a unit of {spec.unit} for {name} (one of: {_units_for(spec.unit)})"
        )
    return si


def _parse_header(header: list[str]) -> tuple[str, list[tuple[str, str, str]]]:
    """Return (time unit, [(column label, channel name, unit), ...])."""
    if not header or not header[0].strip():
        raise InputError("column 1", header[0] if header else "", "time or time[UNIT]")
    first = header[0].strip()
    if first.lower() in _TIME_NAMES:
        t_unit = "s"
    else:
        m = _COLUMN.match(first)
        if not m or m.group(1).lower() not in _TIME_NAMES:
            raise InputError("column 1", first, "the time column: time (s) or time[UNIT], e.g. time[ms]")
        t_unit = m.group(2).strip()
        if si_unit_of(t_unit, field="time unit") != "s":
            raise InputError("time unit", t_unit, f"a unit of time (one of: {_units_for('s')})")
    cols: list[tuple[str, str, str]] = []
    seen: dict[str, int] = {}
    for j, label in enumerate(header[1:], start=2):
        text = label.strip()
        m = _COLUMN.match(text)
        if not m:
            raise InputError(
                f"column {j}", text,
                "NAME[UNIT] with the unit in brackets, e.g. head_acc_x[g] or upper_neck_force_z[N]",
            )
        name, unit = m.group(1), m.group(2).strip()
        check_unit(name, unit, field=f"{name} unit")  # unknown name -> InputError from vocabulary
        if name in seen:
            raise InputError(f"column {j}", text, f"each channel once ({name} is also column {seen[name]})")
        seen[name] = j
        cols.append((text, name, unit))
    if not cols:
        raise InputError("columns", header, "a time column and at least one channel column")
    return t_unit, cols


#: Data lines parsed per block: bounds the text held in memory at once (a block of 82 columns
#: at 8 bytes a cell is about 3 MB of text).
_BLOCK_LINES = 4096
#: Peak memory of :func:`read_csv` plus ``pedsafe criteria`` above the process baseline, per byte
#: of file, that the reader plans for: the bound of 3 (measured 2.2 x on a 21 MB and 1.9 x on a
#: 173 MB file of 8-byte cells, benchmarks/criteria_memory.py; a file of shorter cells holds more
#: float64 values per byte and needs more). A file whose need exceeds the memory available is
#: refused before it is read.
CSV_MEMORY_PER_FILE_BYTE = 3.0
#: Peak memory of ``pedsafe criteria`` per value of the file, bytes: 331 MB above the baseline for
#: the 22.0 million values of the 173 MB benchmark file = 15.1 bytes (the float64 values twice,
#: about), rounded up. Used once the first block shows how many values a byte of the file holds,
#: so a file of short cells (more values per byte) is refused before it is read further.
CSV_MEMORY_PER_VALUE = 20.0


def _skip(raw: str) -> bool:
    """Blank lines, ``#`` comment lines and lines of empty cells only are ignored."""
    text = raw.strip()
    return not text or text.startswith("#") or not text.strip(", \t")


def _bad_cell(row_text: str, line: int, labels: list[str]) -> InputError | None:
    """The error naming the first bad cell (or wrong cell count) of one data line, if any."""
    row = next(csv.reader([row_text]))
    if len(row) != len(labels):
        return InputError(f"line {line}", f"{len(row)} cells", f"{len(labels)} cells, as the header")
    for label, cell in zip(labels, row, strict=True):
        where = f"{label}, line {line}"
        text = cell.strip()
        if not text:
            return InputError(where, cell, "a number (empty cells are not allowed)")
        try:
            v = float(text)
        except ValueError:
            return InputError(where, cell, "a number")
        if not np.isfinite(v):
            return InputError(where, cell, "a finite number (no NaN or inf)")
    return None


def _parse_block(block: list[str], lines: list[int], labels: list[str]) -> np.ndarray:
    """Parse data lines into a (rows, columns) float table; a bad cell is named by line and column."""
    try:
        arr = np.loadtxt(block, delimiter=",", dtype=float, ndmin=2, comments=None, quotechar='"')
    except ValueError:
        arr = None
    if arr is not None and arr.shape == (len(block), len(labels)) and np.isfinite(arr).all():
        return arr
    for raw, line in zip(block, lines, strict=True):
        err = _bad_cell(raw, line, labels)
        if err is not None:
            raise err
    raise AssertionError("unreachable: a bad cell was not found")  # pragma: no cover


def read_csv(path) -> ChannelSet:
    """Read channels from a pedsafe CSV file.

    Parameters
    ----------
    path : str or path-like
        CSV file. Lines starting with ``#`` and blank lines are ignored. The first other line is
        the header: ``time`` (s) or ``time[UNIT]``, then ``NAME[UNIT]`` columns with names from
        :data:`pedsafe.signals.vocabulary.CHANNELS`.

    Returns
    -------
    ChannelSet
        One channel per column, in SI units, on the file's time base (s), which all channels
        share (one read-only array).

    Raises
    ------
    InputError
        Missing file; a file too large for the memory available (checked before reading,
        :data:`CSV_MEMORY_PER_FILE_BYTE`); unknown channel name or unit; a unit of the wrong
        dimension; a column without ``[UNIT]``; empty, non-numeric, NaN or infinite cells; a row
        with the wrong number of cells; time not strictly increasing; fewer than two rows. The
        error names the column and the file line.

    Notes
    -----
    The file is streamed: blocks of :data:`_BLOCK_LINES` lines are parsed by numpy's C reader
    (``numpy.loadtxt``) and kept column by column, so the text is never held whole and each
    value is stored once as float64 (peak memory of ``pedsafe criteria`` 1.9-2.2 x the file size
    for 8-byte cells, benchmarks/criteria_memory.py).
    """
    p = Path(path)
    if not p.is_file():
        raise InputError("path", str(p), "an existing CSV file")
    size = p.stat().st_size
    check_memory("path", str(p), CSV_MEMORY_PER_FILE_BYTE * size,
                 f"{CSV_MEMORY_PER_FILE_BYTE:g} x the file's {size / 1e6:.0f} MB")
    with open(p, encoding="utf-8-sig", errors="replace", newline="") as fh:
        header: list[str] | None = None
        line = 0
        for raw in fh:
            line += 1
            if _skip(raw):
                continue
            header = next(csv.reader([raw]))
            break
        if header is None:
            raise InputError("path", str(p), "a CSV file with a header line and data rows")
        t_unit, cols = _parse_header(header)
        labels = [header[0].strip()] + [c[0] for c in cols]
        columns: list[list[np.ndarray]] = [[] for _ in labels]
        block_lines: list[np.ndarray] = []  # file line of every row, block by block
        block: list[str] = []
        lines: list[int] = []
        n_rows = 0

        def flush():
            nonlocal n_rows
            if not block_lines:  # the first block: how many values does a byte of this file hold?
                per_byte = len(block) * len(labels) / max(1, sum(len(r) for r in block))
                values = per_byte * size
                check_memory("path", str(p), CSV_MEMORY_PER_VALUE * values,
                             f"about {values / 1e6:.3g} million values x {CSV_MEMORY_PER_VALUE:g} bytes")
            table = _parse_block(block, lines, labels)
            for j in range(len(labels)):
                columns[j].append(np.ascontiguousarray(table[:, j]))
            block_lines.append(np.asarray(lines, dtype=np.int64))
            n_rows += len(block)
            block.clear()
            lines.clear()

        for raw in fh:
            line += 1
            if _skip(raw):
                continue
            block.append(raw)
            lines.append(line)
            if len(block) >= _BLOCK_LINES:
                flush()
        if block:
            flush()
    if n_rows < 2:
        raise InputError("rows", n_rows, "at least 2 data rows")
    line_of = np.concatenate(block_lines)
    block_lines.clear()
    t_raw = np.concatenate(columns[0])
    columns[0] = []
    t, _ = to_si(t_raw, t_unit, field="time unit")
    dt = np.diff(t)
    if (dt <= 0).any():
        i = int(np.flatnonzero(dt <= 0)[0])
        kind = "duplicate time" if dt[i] == 0 else "time decreases"
        raise InputError(
            f"{labels[0]}, line {int(line_of[i + 1])}", _cell_text(p, int(line_of[i + 1])),
            f"strictly increasing time ({kind}: line {int(line_of[i])} has {_cell_text(p, int(line_of[i]))})",
        )
    del dt, t_raw, line_of
    t = np.asarray(t, dtype=float)
    t.flags.writeable = False
    channels = []
    for j, (_label, name, unit) in enumerate(cols, start=1):
        raw_values = np.concatenate(columns[j])
        columns[j] = []  # free this column's blocks before the next one is built
        values, si = to_si(raw_values, unit, field=f"{name} unit")
        del raw_values
        values = np.asarray(values, dtype=float)
        values.flags.writeable = False
        channels.append(Channel(name, si, t, values))
    return ChannelSet(channels)


def _cell_text(path: Path, line: int) -> str:
    """The first cell of file line ``line`` (1-based), as written (for an error message)."""
    with open(path, encoding="utf-8-sig", errors="replace", newline="") as fh:
        for k, raw in enumerate(fh, start=1):
            if k == line:
                return next(csv.reader([raw]))[0].strip()
    return ""  # pragma: no cover - the line was read before


def read_channels(path, *, strict: bool = False) -> ChannelSet:
    """Read channels from a CSV file or an ISO-MME folder (or its ``.mme`` file).

    Parameters
    ----------
    path : str or path-like
        A ``.csv`` file, an ISO-MME test folder, or the ``.mme`` file inside one.
    strict : bool
        ISO-MME only: raise on channel codes pedsafe does not map (default: skip them with an
        :class:`~pedsafe.signals.isomme.IsoMmeWarning`).
    """
    p = Path(path)
    if p.is_dir():
        return read_iso_mme(p, strict=strict)
    if p.is_file():
        suffix = p.suffix.lower()
        if suffix == ".csv":
            return read_csv(p)
        if suffix == ".mme":
            return read_iso_mme(p.parent, strict=strict)
        raise InputError("path", str(p), "a .csv file, an ISO-MME folder or its .mme file")
    raise InputError("path", str(p), "an existing .csv file or ISO-MME folder")
