"""The package's import graph: no cycles, at most nine levels, ROS only in ``ros/``.

Imports under ``if TYPE_CHECKING:`` are annotations only, never run: they are left out.
"""

import ast
import functools

from conftest import ROOT

PACKAGE = ROOT / 'lidartune_ros'
ROS = ('rclpy', 'rcl_interfaces', 'sensor_msgs', 'nav_msgs', 'std_msgs', 'std_srvs',
       'geometry_msgs', 'builtin_interfaces')


def _module(path) -> str:
    name = '.'.join(path.relative_to(ROOT).with_suffix('').parts)
    return name.removesuffix('.__init__')


def _imports() -> dict[str, set[str]]:
    """Each module's runtime imports: package modules, and top-level names of others."""
    graph = {}
    for path in PACKAGE.rglob('*.py'):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and getattr(node.test, 'id', '') == 'TYPE_CHECKING':
                node.body = []
        names = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                names |= {f'{node.module}.{a.name}' for a in node.names} | {node.module}
            elif isinstance(node, ast.Import):
                names |= {a.name for a in node.names}
        graph[_module(path)] = names
    return graph


def test_no_cycles_and_at_most_nine_levels():
    graph = _imports()
    deps = {m: {n for n in names if n in graph and n != m} for m, names in graph.items()}

    open_ = []  # the modules being measured: one met again closes a cycle

    @functools.cache
    def depth(module: str) -> int:
        assert module not in open_, f'import cycle: {" -> ".join(open_ + [module])}'
        open_.append(module)
        levels = 1 + max((depth(d) for d in deps[module]), default=0)
        open_.pop()
        return levels
    deepest = max(graph, key=depth)
    assert depth(deepest) <= 9, deepest


def test_only_the_ros_folder_imports_ros():
    users = {m for m, names in _imports().items()
             if any(n.split('.')[0] in ROS for n in names)}
    assert users and all(m.startswith('lidartune_ros.ros.') for m in users), sorted(users)


MAX_MODULE_LINES, MAX_FUNCTION_LINES, MAX_README_LINES = 300, 60, 150


def test_modules_and_functions_stay_small():
    long_modules, long_functions = [], []
    for path in PACKAGE.rglob('*.py'):
        text = path.read_text()
        if text.count('\n') > MAX_MODULE_LINES:
            long_modules.append(f'{_module(path)}: {text.count(chr(10))} lines')
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long_functions.append(f'{_module(path)}.{node.name}: {lines} lines')
    assert not long_modules and not long_functions, long_modules + long_functions


def test_the_readme_is_a_front_page():
    lines = (ROOT / 'README.md').read_text().count('\n')
    assert lines <= MAX_README_LINES, f'README.md: {lines} lines; move detail to docs/'
