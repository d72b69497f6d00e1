"""The body of ``drmpc scenarios``: the library, each scenario's zones, obstacles, duration.

Its own module, light to import (the schema only): listing the library loads no campaign,
report or figure library. ``library.list_scenarios`` is looked up when the command runs, so a
test can replace it.
"""

from __future__ import annotations

from typing import Any

from rich.console import Console

import scenarios.schema.library as library
from scenarios.cli.common import print_json
from scenarios.errors import ScenarioPackageError
from scenarios.schema.config import load_scenario

__all__ = ["list_library"]


def list_library(as_json: bool) -> None:
    """``drmpc scenarios``: the library, each scenario's zones, obstacles and duration."""
    entries = []
    for entry in library.list_scenarios():
        item: dict[str, Any] = {"name": entry.name, "description": entry.description,
                                "path": str(entry.path), "default": entry.name ==
                                library.DEFAULT_SCENARIO}
        try:
            sc = load_scenario(entry.path)
        except ScenarioPackageError as err:
            item["error"] = str(err)
        else:
            item.update({
                "zones": [{"name": z.name, "e": list(z.e)} for z in sc.zones],
                "obstacles": len(sc.obstacles), "duration": sc.timing.duration,
                "goal": list(sc.goal.position), "has_path": sc.goal.path is not None,
                "controller_default": sc.controller.default})
        entries.append(item)
    if as_json:
        print_json({"library": str(library.library_dir()), "scenarios": entries})
        return
    console = Console(highlight=False)
    console.print(f"scenario library ({library.library_dir()}); use a name wherever SCENARIO "
                  "is asked, or copy a file and edit it\n")
    for item in entries:
        tag = " [green](default)[/green]" if item["default"] else ""
        console.print(f"[bold]{item['name']}[/bold]{tag}: {item['description']}")
        if "error" in item:
            console.print(f"    [red]invalid:[/red] {item['error']}")
            continue
        zones = ", ".join(f"{z['name']} e=({z['e'][0]:g}, {z['e'][1]:g})"
                          for z in item["zones"]) or "none"
        console.print(f"    zones: {zones}; {item['obstacles']} obstacles; "
                      f"{item['duration']:g} s; controller for `drmpc run`: "
                      f"{item['controller_default']}")
