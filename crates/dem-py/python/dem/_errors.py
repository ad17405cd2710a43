"""The exception tree of ``dem``; the native module raises these classes."""


class DemError(Exception):
    """Base class of every error the engine reports."""


class ConfigError(DemError, ValueError):
    """Bad input: a case, an override, an option or an array the engine refuses."""


class UnstableError(DemError, RuntimeError):
    """The run became numerically unsound (NaN, a particle left the container)."""


class FileError(DemError, OSError):
    """Reading or writing a case, result or state file failed."""
