"""The Examples sections of pedsafe's docstrings run, and print what they show.

Every module of ``src/pedsafe`` whose source holds a ``>>>`` example is listed in
:data:`MODULES` (a test fails when one is missing), and each is run with :func:`doctest.testmod`:
any example whose output differs fails the test.
"""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

import pedsafe

SRC = Path(pedsafe.__file__).resolve().parent
#: Modules with runnable examples.
MODULES = (
    "pedsafe.assessment",
    "pedsafe.criteria.head",
    "pedsafe.criteria.neck",
    "pedsafe.impact.run",
    "pedsafe.impact.scenario",
    "pedsafe.loss.montecarlo",
    "pedsafe.risk.functions",
    "pedsafe.scatter",
    "pedsafe.sensitivity.sobol",
    "pedsafe.signals.example",
    "pedsafe.signals.filters",
    "pedsafe.study.run",
    "pedsafe.study.synthetic",
    "pedsafe.units",
    "pedsafe.vehicle.design",
)
#: Float output is printed rounded in the examples; ``...`` stands for a long tail of a message.
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def test_every_module_with_examples_is_listed():
    with_examples = {_module_name(p) for p in SRC.rglob("*.py") if ">>> " in p.read_text(encoding="utf-8")}
    assert with_examples == set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=FLAGS, verbose=False, report=True)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed (output above)"
