"""The library of ready scenarios shipped in ``scenarios/library/*.toml``."""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from scenarios.schema.schema_types import MAX_NAME, NAME_PATTERN

__all__ = ["DEFAULT_SCENARIO", "LibraryEntry", "library_dir", "library_path", "list_scenarios"]

DEFAULT_SCENARIO = "three_zones"
"""Name of the default scenario (the paper's three zones with obstacles)."""


@dataclass(frozen=True)
class LibraryEntry:
    """One scenario of the library.

    Attributes
    ----------
    name : str
        Library name (the file stem), usable wherever a scenario is asked for.
    description : str
        The file's one-line description.
    path : pathlib.Path
        The TOML file.
    """

    name: str
    description: str
    path: Path


def library_dir() -> Path:
    """Return the directory that holds the library's TOML files."""
    return Path(__file__).parents[1] / "library"


def library_path(name: str) -> Path | None:
    """Return the file of library scenario ``name``, or None if there is none.

    Only a plain name (``NAME_PATTERN`` of :mod:`scenarios.schema.schema_types`: no ``/``, no
    ``..``) can name a library scenario, so a name never reaches outside the library.
    """
    if len(name) > MAX_NAME or not re.fullmatch(NAME_PATTERN, name) or ".." in name:
        return None
    path = library_dir() / f"{name}.toml"
    return path if path.is_file() and path.parent == library_dir() else None


def list_scenarios() -> list[LibraryEntry]:
    """List the library scenarios, the default first, then by name.

    Returns
    -------
    list of LibraryEntry
    """
    entries = []
    for path in sorted(library_dir().glob("*.toml")):
        try:
            description = tomllib.loads(path.read_text(encoding="utf-8")).get("description", "")
        except tomllib.TOMLDecodeError:
            description = "(unreadable file)"
        entries.append(LibraryEntry(path.stem, str(description), path))
    entries.sort(key=lambda e: (e.name != DEFAULT_SCENARIO, e.name))
    return entries
