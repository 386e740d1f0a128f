"""Exceptions shared by the model fidelities."""


class StepFailure(RuntimeError):
    """A step could not be computed; the model's state is unchanged.

    `kind` names the failure in the FMU's log (each fidelity's subclass sets its own)."""
    kind = "step failure"
