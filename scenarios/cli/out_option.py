"""The parser of the output options (``--out``): an empty path is refused, not read as ``.``.

``typer`` turns ``--out ""`` (an unset shell variable: ``drmpc run -o "$OUT"``) into
``Path("")``, which is ``Path(".")``: the command would write into the current folder, beside
whatever is there. The parser sees the text as given and refuses it (exit 2, naming the
option).
"""

from __future__ import annotations

from pathlib import Path

import typer

__all__ = ["OUT_METAVAR", "out_path"]

OUT_METAVAR = "<path>"
"""How the help shows the value of an output option (as for the other path options)."""


def out_path(value: str | Path) -> Path:
    """Return ``value`` as a path; refuse an empty or blank one.

    Raises
    ------
    typer.BadParameter
        If ``value`` is empty or only spaces.
    """
    if isinstance(value, Path):  # a default
        return value
    if not value.strip():
        raise typer.BadParameter("an empty path (an unset shell variable?); give a folder")
    return Path(value)
