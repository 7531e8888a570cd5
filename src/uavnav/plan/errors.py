"""The error the planning tools raise for a malformed path or point list."""

from uavnav.errors import UavnavError


class PathError(UavnavError):
    """A path or point list is malformed: wrong shape, off the grid, or a segment through an
    obstacle."""
