"""Where pantocat's files are, in a checkout of the repository and in an installed package.

The FMU wrappers (``fmus/``) are part of the distribution: in both cases they sit beside the
``master`` and ``models`` packages, under :data:`ROOT` (the checkout, or the site-packages or
``--target`` folder the package is installed in). Only the FMUs' default build folder differs
(:func:`default_build_dir`): ``build/fmus`` in a checkout, a per-user cache folder for an
installed package, never inside site-packages.
"""
from __future__ import annotations

import hashlib
import os
import sys
import tomllib
from importlib import metadata
from pathlib import Path

__all__ = ["ROOT", "in_checkout", "installed_build_dir", "default_build_dir"]

#: the folder holding ``master``, ``models`` and ``fmus``
ROOT = Path(__file__).resolve().parents[1]
PROJECT = "pantocat"


def in_checkout(root: Path = ROOT) -> bool:
    """Whether ``root`` is a checkout (or an unpacked source archive) of pantocat: its
    pyproject.toml names the project. An installed package has no pyproject.toml beside it."""
    try:
        project = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8")).get("project", {})
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False
    return isinstance(project, dict) and project.get("name") == PROJECT


def _version(root: Path) -> str:
    """The version of the distribution installed in ``root`` (its own dist-info, not another
    installation's found first on sys.path)."""
    for dist in metadata.distributions(name=PROJECT, path=[str(root)]):
        return dist.version
    return "unknown"


def _cache_home() -> Path:
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    return Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache"


def installed_build_dir(root: Path = ROOT) -> Path:
    """``${XDG_CACHE_HOME:-~/.cache}/pantocat/fmus/<version>/<installation>``: the FMUs name the
    interpreter that built them and bundle the installed sources, so each installation (the
    folder ``root`` and the environment ``sys.prefix``) has its own."""
    installation = hashlib.sha256(f"{root}\n{sys.prefix}".encode()).hexdigest()[:12]
    return _cache_home() / PROJECT / "fmus" / _version(root) / installation


def default_build_dir() -> Path:
    """Where the FMUs are built unless told: ``build/fmus`` in a checkout, else
    :func:`installed_build_dir`."""
    return ROOT / "build" / "fmus" if in_checkout() else installed_build_dir()
