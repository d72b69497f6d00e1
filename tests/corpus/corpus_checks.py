"""Checks shared by the corpus tests: what a refused input must look like."""

from __future__ import annotations

from pathlib import Path


def snapshot(root: Path) -> dict:
    """Every file and folder under ``root`` with its size and modification time."""
    out = {}
    for path in [root, *root.rglob("*")]:
        st = path.lstat()
        out[str(path.relative_to(root))] = (path.is_dir(), st.st_size, st.st_mtime_ns)
    return out


def error_lines(text: str) -> list[str]:
    """The non-blank lines of ``text``."""
    return [line for line in text.splitlines() if line.strip()]


def assert_one_line(text: str, needles: list[str], where: str) -> None:
    """One line of ``text`` holds every needle, and there is no traceback."""
    lines = error_lines(text)
    assert any(all(n in line for n in needles) for line in lines), (
        f"{where}: no line holds all of {needles}; stderr was:\n{text}")
    assert "Traceback" not in text, f"{where}: traceback\n{text}"
