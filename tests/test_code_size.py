"""The size rules of CONTRIBUTING.md that ruff has no rule for: no function over MAX_FUNCTION_LINES lines and no class
over MAX_CLASS_LINES lines in the project's Python (ruff.toml holds line length and branch complexity).

A function or class counts from its ``def``/``class`` line to its last line (docstring and nested definitions
included, decorators not). Each nested function and method is measured on its own as well."""
from __future__ import annotations

import ast
import functools
from pathlib import Path
from typing import Dict, Iterator, List, Tuple

ROOT = Path(__file__).resolve().parents[1]
MAX_FUNCTION_LINES = 80  # one screen
MAX_CLASS_LINES = 500
# The project's Python: the catkin packages' modules, node scripts and tests, agri_uav, tools/ and these tests.
SOURCE_GLOBS = ("catkin_ws/src/*/src/**/*.py", "catkin_ws/src/*/scripts/**/*.py", "catkin_ws/src/*/test/**/*.py",
                "agri_uav/**/*.py", "tools/**/*.py", "benchmark/**/*.py", "tests/**/*.py")

# Today's definitions over a bound, each to be split: (path, qualified name) -> who is on it. The test fails when an
# entry is no longer over (or gone): take it out then, so this list only shrinks. Never add to it; split instead.
KNOWN_OVER: Dict[Tuple[str, str], str] = {
    # none left: an entry here (file, function or class) names one over the bounds that is being split
}


def source_files() -> List[Path]:
    """Every Python file of SOURCE_GLOBS, each once, sorted."""
    found = {p for pattern in SOURCE_GLOBS for p in ROOT.glob(pattern) if "__pycache__" not in p.parts}
    return sorted(found)


def definitions(tree: ast.AST) -> Iterator[Tuple[str, str, int, int]]:
    """(qualified name, "function"|"class", first line, length in lines) of every def and class in ``tree``."""
    def walk(node: ast.AST, prefix: str) -> Iterator[Tuple[str, str, int, int]]:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}{child.name}"
                kind = "class" if isinstance(child, ast.ClassDef) else "function"
                yield name, kind, child.lineno, child.end_lineno - child.lineno + 1
                yield from walk(child, name + ".")
            else:
                yield from walk(child, prefix)  # defs inside if/try/with blocks keep their parent's prefix
    yield from walk(tree, "")


@functools.lru_cache(maxsize=None)  # one scan for all the tests of this module
def over_bounds() -> Dict[Tuple[str, str], str]:
    """(path, qualified name) -> "path:line name: N lines (> bound)" for every definition over its bound."""
    over: Dict[Tuple[str, str], str] = {}
    for path in source_files():
        rel = path.relative_to(ROOT).as_posix()
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=rel)
        for name, kind, line, length in definitions(tree):
            bound = MAX_CLASS_LINES if kind == "class" else MAX_FUNCTION_LINES
            if length > bound:
                over[(rel, name)] = f"{rel}:{line} {kind} {name}: {length} lines (> {bound})"
    return over


def test_the_measure_counts_functions_methods_nested_and_classes() -> None:
    body = "\n".join(f"            x{i} = {i}" for i in range(MAX_FUNCTION_LINES))  # def line + this = one over
    code = (f"class C:\n    def m(self):\n        pass\n    if True:\n        def f():\n{body}\n"
            f"def g():\n    def inner():\n        pass\n")
    found = {name: (kind, length) for name, kind, _, length in definitions(ast.parse(code))}
    assert found == {"C": ("class", 5 + MAX_FUNCTION_LINES), "C.m": ("function", 2),
                     "C.f": ("function", MAX_FUNCTION_LINES + 1), "g": ("function", 3), "g.inner": ("function", 2)}


def test_the_scan_sees_every_part_of_the_project() -> None:
    files = {p.relative_to(ROOT).as_posix() for p in source_files()}
    for expected in ("catkin_ws/src/uav_sim_bridge/src/uav_sim_bridge/sim_node.py", "tools/mission.py",
                     "benchmark/sim_rtf.py", "tests/test_code_size.py",
                     "catkin_ws/src/drone_ml_main/scripts/commander.py",
                     "catkin_ws/src/uav_common/test/test_frames.py"):
        assert expected in files, expected
    assert not any(f.startswith(("catkin_ws/build/", "catkin_ws/devel/", ".venv/")) for f in files)


def test_no_function_or_class_over_its_bound_but_the_known_ones() -> None:
    new = [text for key, text in sorted(over_bounds().items()) if key not in KNOWN_OVER]
    assert not new, ("over the size bounds (split them; CONTRIBUTING.md: functions short enough for one screen):\n"
                     + "\n".join(new))


def test_each_known_oversize_definition_is_still_over() -> None:
    over = over_bounds()
    fixed = [f"{path} {name}" for path, name in sorted(KNOWN_OVER) if (path, name) not in over]
    assert not fixed, f"within the bounds now (or gone): take them out of KNOWN_OVER in test_code_size.py: {fixed}"


# The simulator node keeps construction, the step hook, the loop and shutdown; each interface is a module of
# uav_sim_bridge/ros/ (docs/architecture.md). A new interface goes there, not here.
SIM_NODE = ROOT / "catkin_ws" / "src" / "uav_sim_bridge" / "src" / "uav_sim_bridge" / "sim_node.py"
MAX_SIM_NODE_LINES = 300


def test_the_simulator_node_stays_under_its_bound() -> None:
    lines = len(SIM_NODE.read_text().splitlines())
    assert lines < MAX_SIM_NODE_LINES, f"{SIM_NODE.name} has {lines} lines (bound {MAX_SIM_NODE_LINES}): move an " \
                                       "interface or a helper into uav_sim_bridge/ros/"
