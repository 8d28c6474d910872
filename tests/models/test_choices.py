"""String choices: one StrEnum each (models.choices), used wherever a choice is checked."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

from eavesguard.models.base import choices
from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_choice
from eavesguard.models.system.spec import DesignSpec, DetectorSpec, SimulationSpec

ROOT = Path(__file__).resolve().parents[2]
ENUMS = [getattr(choices, n) for n in choices.__all__ if n != "values"]


def test_as_choice_gives_the_member_and_names_the_field():
    assert as_choice("relative", "design.objective", choices.Objective) is \
        choices.Objective.RELATIVE
    with pytest.raises(SpecError, match=r"design.objective must be one of 'difference', "
                                         r"'relative', 'ratio'; got 'best'") as info:
        as_choice("best", "design.objective", choices.Objective)
    assert not isinstance(info.value, TypeError)
    with pytest.raises(TypeError, match=r"design.objective must be a string, one of "
                                        r"'difference', 'relative', 'ratio'; got 3"):
        as_choice(3, "design.objective", choices.Objective)


def test_specs_hold_members_that_read_and_print_as_strings():
    d, det, sim = DesignSpec(objective="relative"), DetectorSpec(method="exact"), SimulationSpec()
    assert d.objective is choices.Objective.RELATIVE and d.objective == "relative"
    assert det.method is choices.ThresholdMethod.EXACT and sim.sensor is choices.Sensor.STEADY
    assert f"{d.objective}" == "relative"
    assert json.loads(json.dumps({"objective": d.objective})) == {"objective": "relative"}


def test_cli_choices_come_from_the_enums():
    from eavesguard.reports.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices
    want = {("design", "--objective"): choices.Objective, ("design", "--aggregate"):
            choices.Aggregate, ("design", "--outer"): choices.Outer,
            ("simulate", "--detector"): choices.DetectorKind, ("simulate", "--form"):
            choices.Form, ("threshold", "--method"): choices.ThresholdMethod}
    for (cmd, flag), enum in want.items():
        action = next(a for a in sub[cmd]._actions if flag in a.option_strings)
        assert tuple(action.choices) == choices.values(enum), (cmd, flag)


def _string_tuples(path: Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, (ast.Tuple, ast.List, ast.Set)) and len(node.elts) >= 2 and all(
                isinstance(e, ast.Constant) and isinstance(e.value, str) for e in node.elts):
            yield node.lineno, {e.value for e in node.elts}


@pytest.mark.slow
def test_each_choice_is_spelt_out_only_in_models_choices():
    """No module lists the values of a choice again (a second definition)."""
    sets = {enum.__name__: set(choices.values(enum)) for enum in ENUMS}
    found = []
    for layer in ("models", "design", "reports"):
        for path in sorted((ROOT / layer).rglob("*.py")):
            if path.name == "choices.py":
                continue
            for line, strings in _string_tuples(path):
                for name, values in sets.items():
                    if len(strings & values) >= 2 and strings <= values | {"matrix"}:
                        found.append(f"{path.relative_to(ROOT)}:{line} spells {name}")
    assert found == []
