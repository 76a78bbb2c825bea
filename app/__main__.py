"""``python -m app`` is the ``gearwatch`` console script."""

from app.cli import main

if __name__ == "__main__":
    main()
