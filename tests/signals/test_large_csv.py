"""Large CSV files: streamed, one float64 per value, refused up front when they cannot fit."""

from __future__ import annotations

import numpy as np
import pytest

from pedsafe import storage
from pedsafe.errors import InputError
from pedsafe.signals.readers import CSV_MEMORY_PER_FILE_BYTE, read_csv

# The peak memory of `pedsafe criteria` on a 25 MB file (at most 3 x the file) is measured by
# benchmarks/criteria_memory.py --quick, run in CI by tests/benchmarks/test_quick.py.


def test_blocks_join_to_the_same_channels_as_one_parse(tmp_path, monkeypatch):
    from pedsafe.signals import readers

    rng = np.random.default_rng(5)
    t = np.arange(1000) * 1e-4
    v = rng.normal(size=(1000, 2))
    lines = ["# a comment", "time,head_acc_x[g],upper_neck_force_z[kN]"]
    for i, (a, b) in enumerate(zip(t.tolist(), v.tolist(), strict=True)):
        lines.append(f"{a!r},{b[0]!r},{b[1]!r}")
        if i % 97 == 0:
            lines += ["", "# inside the data", " , "]
    path = tmp_path / "c.csv"
    path.write_text("\n".join(lines) + "\n")
    whole = read_csv(path)
    monkeypatch.setattr(readers, "_BLOCK_LINES", 7)
    blocks = read_csv(path)
    for name in ("head_acc_x", "upper_neck_force_z"):
        np.testing.assert_array_equal(whole[name].values, blocks[name].values)
        np.testing.assert_array_equal(whole[name].time, t)
    np.testing.assert_array_equal(blocks["upper_neck_force_z"].values, v[:, 1] * 1000.0)
    assert np.shares_memory(blocks["head_acc_x"].time, blocks["upper_neck_force_z"].time)  # one time base


def test_bad_cell_in_a_late_block_is_named_by_its_line(tmp_path, monkeypatch):
    from pedsafe.signals import readers

    monkeypatch.setattr(readers, "_BLOCK_LINES", 10)
    rows = [f"{i * 1e-4!r},{i}" for i in range(100)]
    rows[73] = f"{73e-4!r},oops"
    path = tmp_path / "bad.csv"
    path.write_text("time,head_acc_x[g]\n" + "\n".join(rows) + "\n")
    with pytest.raises(InputError) as exc:
        read_csv(path)
    assert exc.value.field == "head_acc_x[g], line 75" and exc.value.value == "oops"


def test_a_file_that_cannot_fit_is_refused_before_it_is_read(tmp_path, monkeypatch):
    path = tmp_path / "big.csv"
    path.write_text("time,head_acc_x[g]\n" + "".join(f"{i * 1e-4!r},{i}\n" for i in range(2000)))
    size = path.stat().st_size
    monkeypatch.setattr(storage, "available_memory_bytes", lambda: int(CSV_MEMORY_PER_FILE_BYTE * size) - 1)
    with pytest.raises(InputError) as exc:
        read_csv(path)
    assert exc.value.field == "path" and "fits in memory" in str(exc.value)
    monkeypatch.setattr(storage, "available_memory_bytes", lambda: int(CSV_MEMORY_PER_FILE_BYTE * size) + 1)
    assert read_csv(path)["head_acc_x"].values.size == 2000


def test_a_file_of_short_cells_is_refused_after_its_first_block(tmp_path, monkeypatch):
    from pedsafe.signals.readers import CSV_MEMORY_PER_VALUE

    path = tmp_path / "short.csv"
    path.write_text("time,head_acc_x[g],head_acc_y[g]\n" + "".join(f"{i},0,0\n" for i in range(5000)))
    size = path.stat().st_size
    values = 3 * 5000
    # enough for 3 x the file, not for the values it holds (about 7 bytes of text per row of 3 values)
    assert CSV_MEMORY_PER_FILE_BYTE * size < CSV_MEMORY_PER_VALUE * values
    monkeypatch.setattr(storage, "available_memory_bytes", lambda: int(CSV_MEMORY_PER_FILE_BYTE * size) + 1)
    with pytest.raises(InputError, match="million values"):
        read_csv(path)
