"""The ``pedsafe`` command line (typer). Each command is also a Python function in its stage."""

from __future__ import annotations

import importlib

import typer

app = typer.Typer(
    name="pedsafe",
    help="Pedestrian-protection design of vehicle front ends, scored by life years lost.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# Each stage's command module defines register(app). Imported lazily so that `import pedsafe`
# does no work and a stage's heavy imports load only when its command runs.
_COMMAND_MODULES = ("criteria", "risk", "loss", "score", "study", "simulate", "optimize", "population",
                    "validate")


def register_commands() -> None:
    """Register every ``pedsafe`` command on :data:`app` (imports each command module).

    ``main`` does this before it runs; call it to drive ``app`` in-process (e.g. with
    ``typer.testing.CliRunner``) with the full command set.
    """
    for name in _COMMAND_MODULES:
        importlib.import_module(f"{__name__}.{name}").register(app)


def main() -> None:
    """Console-script entry point."""
    register_commands()
    app()
