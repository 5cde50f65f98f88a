"""``python -m stzgran``: the same entry point as the ``stzgran`` command."""

from stzgran.cli import main

if __name__ == "__main__":
    main()
