"""The house as docs/architecture.md draws it is the house the import-linter contracts enforce,
and the code above the designs asks objects instead of switching on kinds."""

from __future__ import annotations

import re
import tomllib

from helpers import ROOT


def _contract_layers() -> list:
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    (layers,) = [c for c in data["tool"]["importlinter"]["contracts"] if c["type"] == "layers"]
    return [tuple(sorted(p.strip().removeprefix("acoustics_casadi.") for p in layer.split("|")))
            for layer in layers["layers"]]


def _doc_layers() -> list:
    text = (ROOT / "docs" / "architecture.md").read_text()
    block = text.split("## The layers", 1)[1].split("```text", 1)[1].split("```", 1)[0]
    out = []
    for line in block.strip().splitlines():
        names = re.match(r"^([a-z_]+(?:\s*\|\s*[a-z_]+)*)\s{2,}", line).group(1)
        out.append(tuple(sorted(n.strip() for n in names.split("|"))))
    return out


def test_the_layer_picture_is_the_layers_contract():
    assert _doc_layers() == _contract_layers()


def test_every_subpackage_is_in_a_layer():
    in_layers = {name for layer in _contract_layers() for name in layer}
    packages = {p.parent.name for p in (ROOT / "acoustics_casadi").glob("*/__init__.py")}
    assert packages - {"reference"} == in_layers


def test_no_kind_switches_above_the_designs():
    """No comparison with a design kind's name and no isinstance of a plant type in run/,
    presentation/, persistence/, studies/ and cli/ (they ask the objects)."""
    pat = re.compile(r"(kind|\.name)\s*[!=]=\s*['\"](hinf|lqg|rate[a-z_]*)['\"]"
                     r"|isinstance\([^)]*(TransducerPlant|ModalModel|Plant)\b")
    hits = []
    for sub in ("run", "presentation", "persistence", "studies", "cli"):
        for p in (ROOT / "acoustics_casadi" / sub).rglob("*.py"):
            for i, line in enumerate(p.read_text().splitlines(), 1):
                if pat.search(line):
                    hits.append(f"{p.relative_to(ROOT)}:{i}: {line.strip()}")
    assert hits == []


def test_one_builder_of_eq20():
    """The generalized plant of Eq. 20 is built in one place."""
    builders = []
    for p in (ROOT / "acoustics_casadi").rglob("*.py"):
        text = p.read_text()
        if re.search(r"^def \w*generalized_plant\(", text, flags=re.M):
            builders += [f"{p.relative_to(ROOT)}:{m.group(0)}"
                         for m in re.finditer(r"^def \w*generalized_plant\(", text, flags=re.M)]
    # the one builder; discretise.py's delayed/discrete variants transform a built plant
    assert [b for b in builders if "implement/discretise.py" not in b] == [
        "acoustics_casadi/synthesis/generalized.py:def generalized_plant("]
