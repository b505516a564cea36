"""Errors that reach the user as a one-line message rather than a traceback."""


class InputError(ValueError):
    """Bad user input: a parameter out of range, an unknown name, a missing or malformed scene file."""


class StopSimulation(Exception):
    """Raised by a callback to end the run; ``reason`` goes to the summary. ``finished=True`` marks a
    normal end before t_end (e.g. a steady state averaged), anything else a failure."""

    def __init__(self, reason: str, details: dict = None, finished: bool = False):
        super().__init__(reason)
        self.reason = reason
        self.details = details or {}
        self.finished = finished


class OutputError(OSError):
    """An output that could not be written (a full disk, a file size limit, a folder made read-only),
    naming the file and the cause. The file it would have replaced is left as it was."""

    def __init__(self, path, cause: str):
        super().__init__(f"cannot write {path}: {cause}")
        self.path, self.cause = str(path), cause

    def __str__(self) -> str:
        return self.args[0]


def cause_of(exc: OSError, path=None) -> str:
    """What an OSError from writing ``path`` means, in words: its message, and for a file size
    limit or a full disk, which of them."""
    return described(exc.errno, exc.strerror or str(exc) or type(exc).__name__, path)


def described(code, text: str, path=None) -> str:
    """``text`` of a write's failure with errno ``code``: for a file size limit (EFBIG), the limit;
    for a full disk (ENOSPC), the bytes free beside ``path``."""
    import errno
    import os
    import resource
    import shutil

    if code == errno.EFBIG:
        limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        return text + (f" (the file size limit of {limit} bytes is reached)" if limit != resource.RLIM_INFINITY else "")
    if code == errno.ENOSPC and path is not None:
        try:
            return text + f" ({shutil.disk_usage(os.path.dirname(os.path.abspath(path))).free} bytes free)"
        except OSError:
            return text
    return text


def require(ok: bool, name: str, value, allowed: str) -> None:
    """Raise InputError naming the parameter, its value and the allowed range unless ``ok``."""
    if not ok:
        raise InputError(f"{name} = {value!r}: {allowed}")
