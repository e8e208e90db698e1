"""Rules of the test suite itself, read from its source: no test can pass without asserting.

A test whose every ``assert`` sits inside a loop passes untested when the loop does not run, so
each such test also asserts outside it (that the loop ran: how many items it went through, or
that what it walks is not empty). A loop over a non-empty literal (``for x in (1, 2):``) or over
``range`` of a positive constant always runs and needs no such check.
"""

import ast
from pathlib import Path

from xdist_groups import BROWSER_GROUP_B, LONGEST_FIRST, group_rank, xdist_group_of

TESTS = Path(__file__).resolve().parents[1]
LOOPS = (ast.For, ast.AsyncFor, ast.While)


def _surely_runs(loop: ast.AST) -> bool:
    if not isinstance(loop, ast.For | ast.AsyncFor):
        return False
    iterable = loop.iter
    if isinstance(iterable, ast.Tuple | ast.List | ast.Set):
        return bool(iterable.elts) and not any(isinstance(e, ast.Starred) for e in iterable.elts)
    return (
        isinstance(iterable, ast.Call)
        and isinstance(iterable.func, ast.Name)
        and iterable.func.id == "range"
        and len(iterable.args) == 1
        and isinstance(iterable.args[0], ast.Constant)
        and isinstance(iterable.args[0].value, int)
        and iterable.args[0].value > 0
    )


def _asserts(node: ast.AST, guarded: bool, found: list[bool]) -> list[bool]:
    """For each ``assert`` under ``node`` (not in nested functions): is it inside a loop that
    may not run?"""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda | ast.ClassDef):
            continue
        if isinstance(child, ast.Assert):
            found.append(guarded)
        inner = guarded or (isinstance(child, LOOPS) and not _surely_runs(child))
        _asserts(child, inner, found)
    return found


def loop_only_tests(root: Path = TESTS) -> list[str]:
    """Tests that assert only inside loops that may not run."""
    flagged = []
    for path in sorted(root.rglob("test_*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.name.startswith(
                "test"
            ):
                guarded = _asserts(node, False, [])
                if guarded and all(guarded):
                    flagged.append(f"{path.relative_to(root)}:{node.lineno} {node.name}")
    return flagged


def test_no_test_asserts_only_inside_a_loop_that_may_not_run():
    assert loop_only_tests() == []


def test_the_rule_sees_a_vacuous_loop_and_a_checked_one(tmp_path):
    (tmp_path / "test_example.py").write_text(
        "def test_vacuous(items):\n"
        "    for item in items:\n"
        "        assert item\n"
        "\n"
        "def test_checked(items):\n"
        "    for item in items:\n"
        "        assert item\n"
        "    assert items\n"
        "\n"
        "def test_literal():\n"
        "    for item in (1, 2):\n"
        "        assert item\n",
        encoding="utf-8",
    )
    assert loop_only_tests(tmp_path) == ["test_example.py:1 test_vacuous"]


def test_the_browser_groups_name_files_that_exist_and_split_them_in_two():
    """Every file the second browser group names is a browser test file (a renamed one would
    fall silently into the first group), and both groups have files."""
    files = sorted((TESTS / "browser").glob("test_*.py"))
    assert {f.name for f in files} >= BROWSER_GROUP_B
    groups = {xdist_group_of(f) for f in files}
    assert groups == {"browser-a", "browser-b"}
    assert xdist_group_of(TESTS / "api" / "test_sites.py") == str(TESTS / "api" / "test_sites.py")


def test_the_longest_groups_name_groups_that_exist():
    """Every group ``LONGEST_FIRST`` names is a browser group or a test file (a renamed file
    would silently lose its early start), and none twice."""
    assert len(set(LONGEST_FIRST)) == len(LONGEST_FIRST)
    for name in LONGEST_FIRST:
        assert name in {"browser-a", "browser-b"} or (TESTS / name).is_file(), name
    slow = group_rank(str(TESTS / "api" / "test_cli.py"), 1)
    assert slow < group_rank(str(TESTS / "api" / "test_times.py"), 1000)
