"""The suite's own rule, kept by a check: no test asserts a wall-clock duration or rate.

Speed varies several-fold between machines and days, so a wall-clock reading (``time.monotonic``,
``time.time``, ``time.perf_counter``, ``datetime.now`` ...) may decide in a test only *whether*
something happened before a generous deadline, never how fast or how well in real time. This
module reads every test module's syntax tree: a value computed from a wall-clock reading
(directly or through names assigned from one, transitively within the function) may appear in
an ``assert`` only compared with a *deadline* (a name containing ``deadline``), as in
``assert time.monotonic() < deadline, "timed out ..."``, or, on a line marked
``# wall-clock order``, compared as it is (no arithmetic on it: an order of instants, such as
"recorded after it was sent", never a duration). Anything else is reported with its file and
line. Speed targets live in ``bench/`` (JSON).
"""

from __future__ import annotations

import ast
from pathlib import Path

TEST_DIR = Path(__file__).resolve().parent

#: ``module.function`` calls that read the wall clock.
WALL_CLOCK_CALLS = {
    ("time", "monotonic"), ("time", "monotonic_ns"), ("time", "time"), ("time", "time_ns"),
    ("time", "perf_counter"), ("time", "perf_counter_ns"), ("time", "process_time"),
    ("datetime", "now"), ("datetime", "utcnow"),
}


def _is_wall_call(node: ast.AST) -> bool:
    if not isinstance(node, ast.Call) or not isinstance(node.func, ast.Attribute):
        return False
    base = node.func.value
    name = base.id if isinstance(base, ast.Name) else (
        base.attr if isinstance(base, ast.Attribute) else None)
    return (name, node.func.attr) in WALL_CLOCK_CALLS


def _names(node: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}


def _tainted(node: ast.AST, taint: set[str]) -> bool:
    """Whether ``node`` reads the wall clock or a name computed from it."""
    return any(_is_wall_call(n) for n in ast.walk(node)) or bool(_names(node) & taint)


def _targets(node: ast.AST) -> set[str]:
    out: set[str] = set()
    for t in ast.walk(node):
        if isinstance(t, ast.Name) and isinstance(t.ctx, ast.Store):
            out.add(t.id)
    return out


def _taint_of(func: ast.AST) -> set[str]:
    """Names assigned (anywhere in ``func``) from a wall-clock reading, to a fixed point."""
    taint: set[str] = set()
    assigns = [n for n in ast.walk(func)
               if isinstance(n, (ast.Assign, ast.AugAssign, ast.AnnAssign, ast.NamedExpr))]
    while True:
        grown = set(taint)
        for a in assigns:
            value = a.value
            if value is not None and _tainted(value, grown):
                grown |= _targets(a.target if not isinstance(a, ast.Assign) else
                                  ast.Tuple(elts=a.targets, ctx=ast.Store()))
        if grown == taint:
            return taint
        taint = grown


def _deadline_check(test: ast.AST, taint: set[str]) -> bool:
    """``clock <op> deadline``, alone or beside untainted parts of an ``and``: allowed."""
    if isinstance(test, ast.BoolOp):
        return all(_deadline_check(v, taint) or not _tainted(v, taint) for v in test.values)
    if isinstance(test, ast.Compare):
        sides = [test.left, *test.comparators]
        return any(isinstance(s, ast.Name) and "deadline" in s.id.lower() for s in sides)
    return False


def _fails(body: list[ast.stmt]) -> bool:
    """A block that fails the test: ``raise`` or ``pytest.fail(...)``."""
    for stmt in body:
        if isinstance(stmt, ast.Raise):
            return True
        if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Call) and \
                isinstance(stmt.value.func, ast.Attribute) and stmt.value.func.attr == "fail":
            return True
    return False


def _judgements(node: ast.AST) -> list[ast.AST]:
    """What ``node`` judges: an assert's test, an ``assert*(...)`` call's arguments, the
    condition of an ``if`` whose block fails the test."""
    if isinstance(node, ast.Assert):
        return [node.test]
    if isinstance(node, ast.Call):
        f = node.func
        name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
        if name.startswith("assert"):
            return [*node.args, *(k.value for k in node.keywords)]
    if isinstance(node, ast.If) and _fails(node.body):
        return [node.test]
    return []


#: Marks an assert that compares wall-clock instants as they are (their order).
ORDER_MARK = "# wall-clock order"


def _order_only(test: ast.AST, taint: set[str]) -> bool:
    """No arithmetic on a wall-clock value: comparisons of instants only."""
    return not any(isinstance(n, (ast.BinOp, ast.UnaryOp)) and _tainted(n, taint)
                   for n in ast.walk(test))


def wall_clock_asserts(source: str, filename: str = "<test>") -> list[str]:
    """``file:line: text`` of every assert that judges a wall-clock value in ``source``."""
    lines = source.splitlines()
    tree = ast.parse(source, filename)
    found = set()
    scopes = [n for n in ast.walk(tree)
              if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))] + [tree]
    for scope in scopes:
        taint = _taint_of(scope)
        for node in ast.walk(scope):
            for judged in _judgements(node):
                if not _tainted(judged, taint) or _deadline_check(judged, taint):
                    continue
                marked = ORDER_MARK in lines[node.lineno - 1]
                if not (marked and _order_only(judged, taint)):
                    found.add(f"{filename}:{node.lineno}: {ast.unparse(judged)}")
    return sorted(found)


def test_no_test_asserts_a_wall_clock_value() -> None:
    offences = []
    for path in sorted(TEST_DIR.glob("*.py")):
        offences += wall_clock_asserts(path.read_text(), path.name)
    assert offences == [], "wall-clock values judged in asserts:\n" + "\n".join(offences)


def test_the_check_finds_what_it_should() -> None:
    """The rule on small sources: each judged value is found, each deadline is not."""
    bad = '''
import time
def test_a():
    t0 = time.monotonic()
    work()
    elapsed = time.monotonic() - t0
    assert elapsed < 2.0
def test_b():
    start = time.perf_counter()
    rate = n / (time.perf_counter() - start)
    assert rate > 100
def test_c():
    assert time.time() - stamp < 0.5
def test_h():
    elapsed = time.perf_counter() - t0
    np.testing.assert_array_less(elapsed, 1.0)
    if elapsed > 2.0:
        pytest.fail("slow")
def test_f():
    t0 = time.time_ns()
    assert t0 + 5 < stamp  # wall-clock order
'''
    good = '''
import time
def test_d():
    deadline = time.monotonic() + 60
    while not done():
        assert time.monotonic() < deadline, "timed out"
    assert count == 3
def test_e():
    assert proc.poll() is None and time.monotonic() < deadline
def test_i():
    while True:
        if time.monotonic() > deadline:
            raise AssertionError("timed out")
def test_g():
    t_before = time.time_ns()
    assert t_before <= stamps[0]  # wall-clock order
'''
    found = wall_clock_asserts(bad, "bad.py")
    assert sorted(int(f.split(":")[1]) for f in found) == [7, 11, 13, 16, 17, 21]
    assert wall_clock_asserts(good, "good.py") == []
