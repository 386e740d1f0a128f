"""Exceptions shared by the model fidelities."""


class StepFailure(RuntimeError):
    """A step could not be computed; the model's state is unchanged."""
