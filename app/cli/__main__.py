"""``python -m app.cli`` is the ``gearwatch`` console script (as is ``python -m app``)."""

from app.cli import main

if __name__ == "__main__":
    main()
