"""Errors a user can act on.

Every check of user input raises a subclass of :class:`UavnavError` with a message that names the
field, cell or file and what was expected. The CLI prints the message and exits with status 2,
without a traceback.
"""


def error_detail(exc: BaseException) -> str:
    """A library's exception as one line for a user error (its type's name when it says
    nothing): the one way a reader quotes what went wrong underneath."""
    return " ".join(str(exc).split()) or type(exc).__name__


def first_few(names: list[str], shown: int = 5) -> str:
    """``names`` for a message: the first ``shown``, then how many more (a folder of 10,000
    foreign files must not make a 10,000-name error line)."""
    more = len(names) - shown
    return ", ".join(names[:shown]) + (f" and {more} more" if more > 0 else "")


class UavnavError(ValueError):
    """Base class of every error caused by user input (map, config, path, export)."""


class MapError(UavnavError):
    """A map is malformed: wrong array, start/goal off the grid or blocked, unreadable file."""


class UnreachableGoalError(MapError):
    """No 6-connected path joins start and goal."""


class MapWarning(UserWarning):
    """A map was read, but not as fully as asked (an open mesh gives only its surface cells)."""


class ConfigError(UavnavError):
    """A configuration field has an unknown name or a value outside its range."""


class TrajectoryError(UavnavError):
    """Waypoints, durations or limits do not admit a trajectory."""


class ExportError(UavnavError):
    """An export cannot be written as asked (bad origin, bad rate)."""


class RunFolderError(UavnavError):
    """An output folder holds another run, or a --resume folder does not match."""


class PathError(UavnavError):
    """A path or point list is malformed: wrong shape, off the grid, or a segment through an
    obstacle."""


class RunInterrupted(Exception):  # noqa: N818 - a signal from the user, not a failure
    """The user stopped a command (Ctrl-C); the message says what was kept and how to go on.

    Not a :class:`UavnavError`: the CLI exits with status 130, as shells expect after SIGINT.
    """
