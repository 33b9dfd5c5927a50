"""Small named exceptions.  The library raises them; the CLI turns each into one line."""


class TdetsmError(Exception):
    """Base of every error tdetsm raises on purpose."""


class UserInputError(TdetsmError):
    """Bad input from a user: a file, a field or an option.  The CLI exits with status 2."""


class ScenarioError(UserInputError):
    """A scenario file (or an override of it) that is not valid."""


class RobotError(UserInputError):
    """A robot that cannot be found or loaded."""


class SimulationDiverged(TdetsmError):
    """A run that left the physical range: non-finite state or runaway tracking error."""

    def __init__(self, message: str, *, t: float, joint: int | None):
        super().__init__(message)
        self.t = t
        self.joint = joint

    def __reduce__(self):  # picklable, so that worker processes can report it
        return (_rebuild_diverged, (str(self), self.t, self.joint))


def _rebuild_diverged(message: str, t: float, joint: int | None) -> SimulationDiverged:
    return SimulationDiverged(message, t=t, joint=joint)


class PluginError(UserInputError):
    """A controller plug-in that cannot be loaded, built or run: its spec and what is wrong.

    Raised inside a run (the plug-in's ``step`` raised, or returned a torque of the wrong shape
    or not finite), it stops that run; a batch or comparison records it and goes on."""


class PluginSpecError(UserInputError):
    """A controller spec that names no plug-in tdetsm can run: its form, a file or module
    that is not there, a name that is not a class, a class without the protocol's methods.
    Found before any run; the CLI exits with status 2.  (What a plug-in does when its code
    runs, at import too, is its runs' ``PluginError``.)"""
