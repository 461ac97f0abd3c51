"""``python -m ehsd``: the command line (see :mod:`ehsd.cli`)."""

from __future__ import annotations

if __name__ == "__main__":
    from ehsd.cli import main

    raise SystemExit(main())
