"""The ``gearwatch`` command line (typer).

Each module in :mod:`app.cli.commands` defines ``register(app)`` and is discovered here, so
commands are added without touching this file. Conventions of ``docs/interfaces.md``:
``--json`` prints exactly one JSON object on stdout; progress and logs go to stderr; exit 0 on
success, 2 on bad input (one-line reason on stderr), 1 on an internal failure.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

import typer

from app.cli import commands
from simulator.errors import GearWatchError

cli = typer.Typer(
    name="gearwatch",
    help="GearWatch: helical-gear wear monitoring from accelerometer recordings.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)



@cli.callback()
def _root() -> None:
    """GearWatch: helical-gear wear monitoring from accelerometer recordings."""


for _mod in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
    importlib.import_module(f"{commands.__name__}.{_mod.name}").register(cli)


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the CLI, mapping errors to the documented exit codes."""
    try:
        cli(args=argv, standalone_mode=False)
    except SystemExit:
        raise
    except typer.Abort:
        sys.exit(1)
    except typer.TyperException as exc:  # usage errors: bad flags, missing arguments
        exc.show()
        sys.exit(2)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except (ValueError, GearWatchError) as exc:
        # bad input: a one-line reason a person can act on
        print(f"error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}",
              file=sys.stderr)
        sys.exit(2)
    except Exception as exc:  # noqa: BLE001 - the documented "internal failure" exit code
        print(f"internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        sys.exit(1)
    sys.exit(0)
