"""Output files: figures, data, the HTML reports, written atomically."""

__all__: list[str] = []
