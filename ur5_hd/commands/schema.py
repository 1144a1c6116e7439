"""JSON Schema of the YAML files, for editors (``ur5-hd schema robot|scenario|sweep``).

The schema describes the files as written: every quantity is an object ``{value, unit,
source}`` whose ``unit`` is a constant, unknown keys are not allowed, and a scenario's
``robot`` is either the path of a robot YAML (relative to the scenario file) or the robot
mapping itself. ``configs/schema/*.schema.json`` are these schemas, committed; each YAML file
in ``configs/`` names its schema in a ``yaml-language-server`` comment on its first line.
"""

from __future__ import annotations

import json
import sys

from pydantic import TypeAdapter

from ur5_hd.config import CONFIG_DIR, RobotConfig, ScenarioConfig
from ur5_hd.sweep.spec import SweepSpec

SCHEMA_DIR = CONFIG_DIR / "schema"

#: file kind -> its config class
KINDS = {"robot": RobotConfig, "scenario": ScenarioConfig, "sweep": SweepSpec}


def _quantity_defaults(node) -> None:
    """Write a quantity field's default in the file's form ``{value, unit}`` (pydantic
    writes the bare value of a field default)."""
    if isinstance(node, dict):
        unit = node.get("properties", {}).get("unit", {}).get("const")
        if unit is not None and "default" in node and not isinstance(node["default"], dict):
            node["default"] = {"value": node["default"], "unit": unit}
        for x in node.values():
            _quantity_defaults(x)
    elif isinstance(node, list):
        for x in node:
            _quantity_defaults(x)


def json_schema(kind: str) -> dict:
    """The JSON Schema of a ``robot``, ``scenario`` or ``sweep`` (spec) YAML file."""
    schema = TypeAdapter(KINDS[kind]).json_schema(mode="validation")
    _quantity_defaults(schema)
    if kind == "scenario":
        inline = schema["properties"]["robot"]
        schema["properties"]["robot"] = {
            "anyOf": [{"type": "string",
                       "description": "path of the robot YAML, relative to this file"},
                      inline],
            "default": "ur5.yaml",
            "description": "the robot: a robot YAML's path or its mapping inline"}
        schema["required"] = [k for k in schema.get("required", []) if k != "robot"]
    out = {"$schema": "https://json-schema.org/draft/2020-12/schema",
           "title": f"ur5-hd {kind} file"}
    out.update({k: v for k, v in schema.items() if k != "title"})
    return out


def schema_text(kind: str) -> str:
    """:func:`json_schema` as the text written to ``configs/schema/<kind>.schema.json``."""
    return json.dumps(json_schema(kind), indent=2) + "\n"


def schema_path(kind: str):
    """Where the committed schema of ``kind`` lives."""
    return SCHEMA_DIR / f"{kind}.schema.json"


def cli_schema(args) -> int:
    """``ur5-hd schema robot|scenario|sweep [--out F]``."""
    text = schema_text(args.kind)
    if args.out is None:
        sys.stdout.write(text)
        return 0
    from ur5_hd.io import atomic_write_text

    atomic_write_text(args.out, text)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0
