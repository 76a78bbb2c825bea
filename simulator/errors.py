"""The project's exception family. HTTP codes and exit codes are mapped in ``app/`` only."""


class GearWatchError(Exception):
    """Base of every error GearWatch raises on purpose."""


class InputError(GearWatchError, ValueError):
    """The caller's input is unusable; the message says what is wrong and how to fix it."""


class ExtrapolationWarning(UserWarning):
    """A correlation or fit is used outside its published validity range."""
