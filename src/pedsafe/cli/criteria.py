"""``pedsafe criteria`` (injury metrics from channels) and ``pedsafe metrics`` (the metric registry)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from ..metrics import METRICS
from .common import handle_errors, print_json

__all__ = ["EXAMPLE_FILE", "example_path", "criteria_command", "metrics_command", "register"]

#: Bundled example record (synthetic; see src/pedsafe/data/examples/README.md).
EXAMPLE_FILE = "pedestrian_40kph.csv"


def example_path() -> Path:
    """Path of the bundled example channels file."""
    return Path(str(resources.files("pedsafe") / "data" / "examples" / EXAMPLE_FILE))


def _format(value: float) -> str:
    return f"{value:.4g}"


@handle_errors
def criteria_command(
    file: Annotated[Path | None, typer.Argument(
        help="Channels: a CSV (time column + NAME[UNIT] columns) or an ISO-MME folder.",
        show_default=False)] = None,
    example: Annotated[bool, typer.Option(
        "--example", help="Use the bundled synthetic example record.")] = False,
    json_out: Annotated[bool, typer.Option(
        "--json", help="Print one JSON object instead of a table.")] = False,
    dummy: Annotated[str, typer.Option(
        "--dummy", help="Nij intercept set (seed Table 4.1).")] = "50M",
) -> None:
    """Injury metrics from time histories (HIC, BrIC, Nij, Cmax, VC, forces, moments, angles)."""
    from ..criteria import evaluate
    from ..signals.readers import read_channels

    if example and file is not None:
        raise InputError("FILE", str(file), "no FILE together with --example")
    if not example and file is None:
        raise InputError("FILE", None, "a channels CSV file or ISO-MME folder, or --example")
    path = example_path() if example else file
    metrics = evaluate(read_channels(path), dummy=dummy)
    if json_out:
        print_json({"metrics": metrics.to_json_dict()})
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"Injury metrics: {Path(path).name}")
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("unit")
    table.add_column("window (s)")
    for name, value in metrics.items():
        w = metrics.windows.get(name)
        table.add_row(name, _format(value), METRICS[name].unit,
                      "" if w is None else f"{w.t1:.4f} - {w.t2:.4f}")
    Console().print(table)


@handle_errors
def metrics_command(
    json_out: Annotated[bool, typer.Option(
        "--json", help="Print one JSON object instead of a table.")] = False,
) -> None:
    """List the metric registry: name, SI unit and description."""
    if json_out:
        print_json({"metrics": {n: {"unit": s.unit, "description": s.description}
                                for n, s in METRICS.items()}})
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title="pedsafe metrics")
    table.add_column("name")
    table.add_column("unit")
    table.add_column("description")
    for name, spec in METRICS.items():
        table.add_row(name, spec.unit, spec.description)
    Console().print(table)


def register(app: typer.Typer) -> None:
    """Add ``criteria`` and ``metrics`` to the ``pedsafe`` app."""
    app.command("criteria")(criteria_command)
    app.command("metrics")(metrics_command)
