"""The errors the tools report (light: no heavy import), and which of them are the user's mistakes.

A user mistake (bad option, bad parameter, missing file, unreachable cluster) is reported by the
command line in one line with exit status 2; an FMU that refused a step or failed, or a study that
could not be completed, with status 1.
"""
from __future__ import annotations

from enum import IntEnum

from master.files import OutputError
from models.params import ParameterError


class UsageError(Exception):
    """A mistake of the user's in the command line: reported in one line, exit status 2."""


class ClusterError(RuntimeError):
    """The Dask cluster of a sweep could not be started or reached (a user mistake: status 2)."""


class StudyError(RuntimeError):
    """The study could not be completed (e.g. some cases failed): status 1."""


class FmiStatus(IntEnum):
    """fmi2Status (FMI 2.0, section 2.1.3)."""

    OK = 0
    WARNING = 1
    DISCARD = 2
    ERROR = 3
    FATAL = 4
    PENDING = 5


class FmuError(RuntimeError):
    """An FMI call failed; ``status`` is the FMI status, ``messages`` what the FMU logged."""

    def __init__(self, message: str, status: int | None = None, messages: list[str] | None = None):
        self.status = status
        self.messages = messages or []
        detail = "; ".join(self.messages[-3:])
        super().__init__(f"{message}" + (f": {detail}" if detail else ""))

    @property
    def fatal(self) -> bool:
        return self.status == FmiStatus.FATAL


#: errors that are the user's mistakes (exit status 2): bad options and parameters, and paths that
#: cannot be read or written (an OSError of ours would be a bug; these come from the user's paths)
USER_MISTAKES: tuple[type[BaseException], ...] = (UsageError, ParameterError, ClusterError, OutputError,
                                                  FileNotFoundError, NotADirectoryError, IsADirectoryError,
                                                  PermissionError, FileExistsError)

#: errors of a run that failed (exit status 1)
RUN_FAILURES: tuple[type[BaseException], ...] = (FmuError, StudyError)


def os_error_text(err: OSError) -> str:
    """An OSError as one line: the path, what the system said, and what to do where it is clear."""
    import errno
    path = f"{err.filename}: " if err.filename else ""
    text = f"{path}{err.strerror or err}"
    if err.errno in (errno.ENOSPC, errno.EDQUOT):
        text += " (free some space, or write elsewhere with --out; nothing was left half-written)"
    elif err.errno == errno.ENAMETOOLONG:
        text += " (at most 255 bytes a name and 4096 a path)"
    elif err.errno == errno.EFBIG:
        text += " (a file size limit of this process or file system; nothing was left half-written)"
    return text


#: OSErrors of the user's paths (status 2); any other is a failure of the run (status 1)
def os_error_status(err: OSError) -> int:
    import errno
    return 2 if err.errno in (errno.ENAMETOOLONG, errno.ENOTDIR, errno.EISDIR, errno.EACCES, errno.EROFS) else 1
