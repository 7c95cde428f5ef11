"""``fsnn schema FORMAT``: print the JSON Schema of a scenario, sweep spec, recipe or model file."""

from __future__ import annotations

import argparse
import sys
from typing import Any

HELP = "print the JSON Schema of a file format (scenario, sweep, recipe, model), for editors"
DESCRIPTION = (
    "Print the JSON Schema (draft 2020-12) of a scenario, sweep-spec or recipe TOML file, or of a "
    "model file, generated from the same pydantic models the loaders validate with. Point an "
    "editor at it (Even Better TOML / taplo: a '#:schema ./scenario.schema.json' first line); "
    "docs/schemas/ holds the files this prints."
)

#: format -> (module, model or function, title)
FORMATS: dict[str, tuple[str, str, str]] = {
    "scenario": ("fsnn_toolbox.sim.schema", "ScenarioFile", "fsnn_toolbox scenario file (TOML)"),
    "sweep": ("fsnn_toolbox.sweep.schema", "SweepSchema", "fsnn_toolbox sweep spec (TOML)"),
    "recipe": ("fsnn_toolbox.report.schema", "RecipeFile", "fsnn_toolbox study recipe (TOML)"),
    "model": ("fsnn_toolbox.model.schema", "ModelDocument", "fsnn_toolbox FSNN model file (JSON)"),
    "robot": ("fsnn_toolbox.robot.spec", "RobotFile", "fsnn_toolbox robot spec (TOML)"),
    "robot-recipe": ("fsnn_toolbox.report.robotreport", "RobotRecipeFile", "fsnn_toolbox robot recipe (TOML)"),
}


def json_schema(name: str) -> dict[str, Any]:
    """The JSON Schema of one file format.

    Parameters
    ----------
    name : {"scenario", "sweep", "recipe", "model"}
        The format.

    Returns
    -------
    dict
        The schema (draft 2020-12), as :func:`fsnn_toolbox._config.json_schema` makes it.
    """
    import importlib

    from .._config import json_schema as make

    module, model, title = FORMATS[name]
    return make(getattr(importlib.import_module(module), model), title, toml=name != "model")


def schema_text(name: str) -> str:
    """The schema as the text ``fsnn schema`` prints and ``docs/schemas/`` ships.

    Parameters
    ----------
    name : str
        The format (see :func:`json_schema`).

    Returns
    -------
    str
        Indented JSON, keys sorted, with a final newline.
    """
    import json

    return json.dumps(json_schema(name), indent=2, sort_keys=True) + "\n"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("format", choices=tuple(FORMATS), help="the file format")
    p.add_argument("--json", action="store_true", help="the same JSON Schema (it is one JSON object)")


def run(args: argparse.Namespace) -> int:
    sys.stdout.write(schema_text(args.format))
    return 0
