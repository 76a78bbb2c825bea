"""``python -m app.cli``: the gearwatch command line."""

from app.cli import main

if __name__ == "__main__":
    main()
