"""The input boundary: configuration files and quantities with units, converted once to SI."""

__all__: list[str] = []
