"""The optimization (and population) ledger names its storage faults as the study's does."""

from __future__ import annotations

import pytest

from pedsafe.errors import StorageError
from pedsafe.optimize.store import OptimizationStore, read_plan


def test_a_damaged_ledger_is_named(tmp_path):
    store = OptimizationStore(tmp_path / "opt", {"objective": "LYLC"})
    assert store.count_runs() == 0
    store.close()
    (tmp_path / "opt" / "ledger.sqlite").write_bytes(b"garbage" * 1000)
    again = OptimizationStore.__new__(OptimizationStore)
    again.path, again._conn = tmp_path / "opt", None
    with pytest.raises(StorageError) as exc:
        again.count_runs()
    assert exc.value.path.endswith("ledger.sqlite") and "damaged" in str(exc.value)


def test_a_garbled_plan_is_named(tmp_path):
    OptimizationStore(tmp_path / "opt", {"objective": "LYLC"}).close()
    (tmp_path / "opt" / "optimize.json").write_text('{"format": "pedsafe.optimize", ')
    with pytest.raises(StorageError) as exc:
        read_plan(tmp_path / "opt")
    assert exc.value.path.endswith("optimize.json") and "not valid JSON" in str(exc.value)
