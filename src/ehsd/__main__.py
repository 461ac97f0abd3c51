"""``python -m ehsd``: the command line (see :mod:`ehsd._cli`)."""

from __future__ import annotations

if __name__ == "__main__":
    from ._cli import main

    raise SystemExit(main())
