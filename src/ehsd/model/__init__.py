"""The drive and its correcting links: parameters, links, scheme, transfer functions."""

__all__: list[str] = []
