"""Design work on the model: sweeps, the study, the criterion, tuning, robustness, the choice."""

__all__: list[str] = []
