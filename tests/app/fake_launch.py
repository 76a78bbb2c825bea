"""Run the ``gearwatch`` CLI with the analysis stand-in (subprocess tests only)."""

from __future__ import annotations

import sys

if __name__ == "__main__":
    from tests.app import fake_analysis

    fake_analysis.install()
    from app.cli import main

    main(sys.argv[1:])
