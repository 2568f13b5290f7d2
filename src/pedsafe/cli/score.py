"""``pedsafe score``: channels -> metrics -> region risks -> life years lost, in one command."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from ..regions import REGIONS
from .common import handle_errors, print_json
from .criteria import example_path

__all__ = ["register", "score_command"]


@handle_errors
def score_command(
    file: Annotated[Path | None, typer.Argument(
        help="Channels: a CSV (time + NAME[UNIT] columns) or an ISO-MME folder.")] = None,
    example: Annotated[bool, typer.Option(
        "--example", help="Use the bundled synthetic example record.")] = False,
    samples: Annotated[int, typer.Option("--samples", help="Virtual pedestrians M (seed: 50,000).")] = 50_000,
    seed: Annotated[int, typer.Option("--seed", help="Seed of numpy.random.default_rng.")] = 0,
    age: Annotated[float | None, typer.Option("--age", help="Pedestrian age, years (default 45).")] = None,
    mass: Annotated[float | None, typer.Option("--mass", help="Pedestrian mass, kg (default 75).")] = None,
    life_expectancy: Annotated[float | None, typer.Option(
        "--life-expectancy", help="Life expectancy LE, years; default: US male life table.")] = None,
    omit_region: Annotated[list[str] | None, typer.Option(
        "--omit-region", help="Region set to MAIS 0 (repeatable), e.g. brain.")] = None,
    fci_table: Annotated[Path | None, typer.Option(
        "--fci-table", help="FCI table CSV (fci_default.csv format), e.g. a licensed one.")] = None,
    dummy: Annotated[str, typer.Option("--dummy", help="Nij intercept set (seed Table 4.1).")] = "50M",
    json_out: Annotated[bool, typer.Option("--json", help="Write one JSON object to stdout.")] = False,
) -> None:
    """Score one impact: injury metrics, risks for 17 body regions, and life years lost."""
    from ..assessment import assess
    from ..signals.readers import read_channels

    if example and file is not None:
        raise InputError("FILE", str(file), "no FILE together with --example")
    if not example and file is None:
        raise InputError("FILE", None, "a channels CSV file or ISO-MME folder, or --example")
    fci = None
    if fci_table is not None:
        from ..loss.tables import read_fci_table

        fci = read_fci_table(fci_table)
    result = assess(
        read_channels(example_path() if example else file),
        dummy=dummy, age=age, mass=mass, life_expectancy=life_expectancy, samples=samples,
        seed=seed, omit_regions=tuple(omit_region or ()), fci_table=fci,
    )
    if json_out:
        print_json(result.to_json_dict())
        return

    from rich.console import Console
    from rich.table import Table

    console = Console()
    risks = Table(title="Region risk: P(MAIS = k), %")
    risks.add_column("region")
    for k in range(7):
        risks.add_column(str(k), justify="right")
    for i, name in enumerate(REGIONS):
        label = name if name not in result.risks.unassessed else f"{name} (not assessed)"
        risks.add_row(label, *(f"{100 * p:.1f}" for p in result.risks.p_exact[i]))
    console.print(risks)
    loss = result.loss
    table = Table(title=f"Poly-trauma loss (M = {loss.samples}, seed {loss.seed}, "
                        f"LE - age = {loss.remaining_years:.2f} y)")
    for col in ("metric", "mean", "std. error", "unit"):
        table.add_column(col, justify="left" if col in ("metric", "unit") else "right")
    for name, unit in (("NISS", ""), ("WBFCI", ""), ("P_death", ""), ("LYLF", "years"),
                       ("LYLD", "years"), ("LYLC", "years")):
        table.add_row(name, f"{getattr(loss, name):.4g}", f"{getattr(loss, name + '_se'):.2g}", unit)
    console.print(table)


def register(app: typer.Typer) -> None:
    """Add ``pedsafe score`` to ``app``."""
    app.command("score")(score_command)
