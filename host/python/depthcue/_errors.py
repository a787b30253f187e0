"""The exceptions of depthcue: one class per code of the SDK's depthcue::Status.

Every error the SDK reports is raised as the class of its code, with the SDK's
one-line message, which names the field, file or address at fault
("dof.aperture_mm = -1 is out of range [0, 1000]"). Each class is also the
built-in exception that fits it, so ``except ValueError`` catches a bad value.
"""


class Error(Exception):
    """Base of every depthcue error; ``code`` is the SDK's StatusCode name."""

    code = "unknown"


class InvalidArgument(Error, ValueError):
    """A value out of its range, a path that is not a field (the message names it)."""

    code = "invalid_argument"


class NotFound(Error, LookupError):
    """A file, device or key that does not exist."""

    code = "not_found"


class Unavailable(Error):
    """A device that cannot be reached or used, a backend this build or machine lacks."""

    code = "unavailable"


class IoError(Error, OSError):
    """Reading or writing a file or socket failed."""

    code = "io_error"


class BadFormat(Error, ValueError):
    """A file or message whose content cannot be parsed."""

    code = "bad_format"


class FailedPrecondition(Error):
    """A call made in the wrong state: a closed device, a protocol version mismatch."""

    code = "failed_precondition"


class Internal(Error):
    """A bug or an unexpected library failure."""

    code = "internal"


class Timeout(Error, TimeoutError):
    """The device did not answer in time."""

    code = "timeout"


class Aborted(Error):
    """A conditional update whose generation no longer matches: read again."""

    code = "aborted"


class PermissionDenied(Error, PermissionError):
    """Refused credentials, or a request this connection's role may not make."""

    code = "permission_denied"
