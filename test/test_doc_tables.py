"""docs/nodes.md's parameter tables are generated from the declarations and kept current."""

from __future__ import annotations

import re
from pathlib import Path

from usv_control.config.doc_tables import BEGIN, END, main, parameter_table, render
from usv_control.config.nodes import NODE_PARAMETERS
from usv_control.params import ParamSpec

DOCS = Path(__file__).resolve().parents[1] / "docs" / "nodes.md"


def test_the_committed_tables_are_the_declarations() -> None:
    text = DOCS.read_text()
    assert render(text) == text, "docs/nodes.md's parameter tables are stale: run make docs"
    assert main(["--check", str(DOCS)]) == 0
    for node, specs in NODE_PARAMETERS.items():  # every node has its table, every row in it
        block = text[text.index(BEGIN.format(node=node)):]
        block = block[:block.index(END)]
        names = re.findall(r"^\| `([^`]+)` \|", block, re.M)
        assert names == [s.name for s in specs()], node


def test_rows_by_hand(tmp_path: Path) -> None:
    specs = [ParamSpec("x.rate_hz", 0.5, "a rate [Hz]", 0.0, 1000.0, open_low=True),
             ParamSpec("flag", True, "on | off"),
             ParamSpec("limits", (2.0, 1.5), "limits [N]", 0.0, None, length=2),
             ParamSpec("mode", "a", "mode", choices=("a", "b"))]
    assert parameter_table(specs).splitlines() == [
        "| parameter | default | valid | meaning |", "|---|---|---|---|",
        "| `x.rate_hz` | `0.5` | (0, 1000] | a rate [Hz] |",
        "| `flag` | `true` | true or false | on \\| off |",
        "| `limits` | `[2.0, 1.5]` | 2 floats, each in [0, inf] | limits [N] |",
        "| `mode` | `a` | one of a, b | mode |"]
    # a stale table is found and rewritten, the prose around it is kept
    doc = tmp_path / "nodes.md"
    doc.write_text(f"intro\n{BEGIN.format(node='usv_excite')}\n| old |\n{END}\nafter\n")
    assert main(["--check", str(doc)]) == 1
    assert main([str(doc)]) == 0
    text = doc.read_text()
    assert text.startswith("intro\n") and text.endswith(f"{END}\nafter\n")
    assert main(["--check", str(doc)]) == 0 and "| old |" not in text
