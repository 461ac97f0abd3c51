"""The ``ehsd`` command line."""

__all__: list[str] = []
