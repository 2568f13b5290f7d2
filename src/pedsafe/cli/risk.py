"""``pedsafe risk``: P(MAIS >= k) and P(MAIS = k) per body region from a metrics JSON file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..metrics import Metrics
from ..regions import REGIONS
from .common import handle_errors, print_json

__all__ = ["register", "risk_command"]


@handle_errors
def risk_command(
    metrics: Annotated[Path, typer.Argument(help="Metrics JSON (output of `pedsafe criteria --json`, or name -> SI value).")],
    json_out: Annotated[bool, typer.Option("--json", help="Write one JSON object to stdout.")] = False,
    age: Annotated[float | None, typer.Option("--age", help="Pedestrian age, years (default 45).")] = None,
    mass: Annotated[float | None, typer.Option("--mass", help="Pedestrian mass, kg (default 75).")] = None,
    ais1: Annotated[bool, typer.Option("--ais1", help="Include AIS1 (laceration) functions; the seed ignores AIS1.")] = False,
    crossing: Annotated[str, typer.Option("--crossing", help="Crossing fix: raise_lower (seed) or cap_higher.")] = "raise_lower",
    reading: Annotated[
        str, typer.Option("--reading", help="Region levels: seed (AIS 2-5, wrist/lumbar substitutes) or table_f1 (AIS 2-4).")
    ] = "seed",
) -> None:
    """Injury risk per body region: P(MAIS >= k) and P(MAIS = k), k = 0..6."""
    from ..risk import DEFAULT_SUBJECT, Subject, evaluate

    subject = Subject(
        DEFAULT_SUBJECT.age_years if age is None else age,
        DEFAULT_SUBJECT.mass_kg if mass is None else mass,
    )
    result = evaluate(Metrics.read_json(metrics), subject, ais1=ais1, crossing=crossing, reading=reading)
    if json_out:
        print_json(result.to_json_dict())
        return

    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"P(MAIS >= k) by region (age {subject.age_years:g} y, mass {subject.mass_kg:g} kg, "
                        f"reading {result.reading})")
    table.add_column("region")
    for k in range(1, 7):
        table.add_column(f"AIS{k}+", justify="right")
    table.add_column("governing AIS2+ / note")
    for i, name in enumerate(REGIONS):
        if name in result.unassessed:
            why = "no risk function" if name in result.no_risk_function else "missing metrics"
            table.add_row(name, *["-"] * 6, f"not assessed ({why})")
            continue
        row = [f"{result.p_at_least[i, k]:.3f}" for k in range(1, 7)]
        table.add_row(name, *row, result.governing[i][1] or "-")
    Console().print(table)


def register(app: typer.Typer) -> None:
    """Add the ``risk`` command to ``app``."""
    app.command("risk")(risk_command)
