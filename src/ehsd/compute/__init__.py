"""Computation on the model: exact simulation, transient figures, stability, frequency domain."""

__all__: list[str] = []
