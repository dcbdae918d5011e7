"""Exceptions that the command line maps to exit codes."""


class BakeInputError(ValueError):
    """Bad input or bad arguments: exit status 2, one line on stderr.

    The message says what is wrong and, where it can, how to fix it.
    """


class BakeInternalError(RuntimeError):
    """Something failed that the user could not have prevented: exit status 1."""


class SchedulerUnreachable(RuntimeError):
    """The Dask scheduler could not be reached: exit status 4."""


class BakeWriteError(RuntimeError):
    """The system refused to write an output (no space left, file too large,
    quota exceeded, an I/O error): exit status 5, one line naming the file
    and the cause.  Neither the user's input (2) nor a bug (1)."""
