"""Maps that cannot drift: no issue-tracker numbers in code, tests or docs (they mean nothing to a
reader of the repository), and no ``__init__`` docstring listing what its package imports (the
layering test and docs/architecture.md say that, in one place)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("usv_control", "usv_sim", "usv_msgs_py", "test", "bench", "docs", "config", "launch")
ISSUE = re.compile(r"\bissues? #?\d+|\bissue's\b|\(issue\b", re.IGNORECASE)
IMPORT_CLAIM = re.compile(r"\bimports? (only|the core|``)|\bmay import\b|\bnever imports\b",
                          re.IGNORECASE)


def _files():
    for folder in FOLDERS:
        for path in sorted((ROOT / folder).rglob("*")):
            if path.suffix in {".py", ".md", ".yaml"} and "__pycache__" not in path.parts:
                yield path
    yield ROOT / "README.md"


def test_no_issue_numbers():
    this = Path(__file__).resolve()
    found = [f"{p.relative_to(ROOT)}:{n}: {line.strip()}"
             for p in _files() if p.resolve() != this
             for n, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
             if ISSUE.search(line)]
    assert not found, "\n".join(found)


def test_package_docstrings_leave_the_import_rules_to_the_layering():
    found = []
    for pkg in ("usv_control", "usv_msgs_py"):
        for init in sorted((ROOT / pkg).rglob("__init__.py")):
            doc = ast.get_docstring(ast.parse(init.read_text())) or ""
            found += [f"{init.relative_to(ROOT)}: {m.group(0)!r}"
                      for m in IMPORT_CLAIM.finditer(doc)]
    assert not found, "\n".join(found)


def test_the_patterns_catch_what_they_are_for():
    assert ISSUE.search("Targets (issue 13): lockstep") and ISSUE.search("the issue's target")
    assert not ISSUE.search("no underflow issue: negligible nodes")
    assert IMPORT_CLAIM.search("imports only ``params``") and IMPORT_CLAIM.search("may import")
