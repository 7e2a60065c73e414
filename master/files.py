"""Small file-system helpers shared by the writers of results folders and sweep tables."""
from __future__ import annotations

import os


def _read_umask() -> int:
    mask = os.umask(0)          # read once, at import: os.umask can only be read by setting it
    os.umask(mask)
    return mask


#: the process's umask, for files and folders that tempfile makes private and that are then
#: published under their final name
UMASK = _read_umask()
