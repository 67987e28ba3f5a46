"""Locate the data folders (robots/, scenes/, data/) in a checkout or an installed wheel.

In a checkout they sit at the repository root next to ``telekit/``; in a wheel they are
installed as the package-data folders ``telekit/robots`` etc. (see pyproject.toml).
"""

from __future__ import annotations

from pathlib import Path

from telekit.errors import UserError

__all__ = ["asset_dir", "asset_path"]

_PACKAGE_DIR = Path(__file__).resolve().parent
_FOLDERS = ("robots", "scenes", "data")


def asset_dir(folder: str) -> Path:
    """Return the directory of one of the data folders ``robots``, ``scenes`` or ``data``."""
    if folder not in _FOLDERS:
        raise ValueError(f"unknown asset folder {folder!r}; expected one of {_FOLDERS}")
    for candidate in (_PACKAGE_DIR / folder, _PACKAGE_DIR.parent / folder):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"asset folder {folder!r} not found next to {_PACKAGE_DIR}")


def asset_path(folder: str, relative: str) -> Path:
    """Return ``folder/relative``; raise :class:`UserError` when it does not exist."""
    path = asset_dir(folder) / relative
    if not path.exists():
        raise UserError(f"{folder}/{relative} not found (looked in {path.parent})")
    return path
