"""Exceptions of the model package. They subclass the built-ins so callers can catch either."""


class RotorFileError(ValueError):
    """A rotor file is unreadable or describes an impossible rotor.

    The message names the file, the table (with its index), the key and the offending value.
    """


class BearingModelError(ValueError):
    """Bearing geometry or load that the bearing model cannot accept (names the value)."""


class ResponseMapError(ValueError):
    """A response-map file is missing fields, has inconsistent shapes or a wrong content hash."""
