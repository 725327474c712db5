"""package.xml declares what the package imports, with keys rosdep resolves."""

import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KEYS = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'matplotlib': 'python3-matplotlib',
        'yaml': 'python3-yaml', 'sqlalchemy': 'python3-sqlalchemy', 'tqdm': 'python3-tqdm',
        'rosbags': 'python3-rosbags-pip', 'jinja2': 'python3-jinja2',
        'psycopg': 'python3-psycopg2'}  # psycopg 3 is optional: psycopg2 drives postgresql://


def _imported_modules() -> set[str]:
    modules = set()
    for path in (ROOT / 'lidartune_ros').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                modules |= {alias.name.split('.')[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules.add(node.module.split('.')[0])
    return modules - set(sys.stdlib_module_names) - {'lidartune_ros'}


def _declared() -> tuple[set[str], set[str]]:
    """The dependency keys of package.xml, and the modules its comment calls pip-only."""
    text = (ROOT / 'package.xml').read_text()
    keys = {e.text for e in ET.fromstring(text) if e.tag.endswith('depend')}
    pip_only = set(re.search(r'pip-only:([^-]*)-->', text).group(1).split())
    return keys, pip_only


def test_every_imported_module_is_declared_or_named_pip_only():
    keys, pip_only = _declared()
    missing = [m for m in sorted(_imported_modules())
               if KEYS.get(m, m) not in keys and m not in pip_only]
    assert not missing, f'not in package.xml: {missing}'


def test_every_key_is_one_rosdep_resolves():
    keys, _ = _declared()
    known = {line.strip() for line in (ROOT / 'test' / 'rosdep_keys.txt').read_text().splitlines()
             if line.strip() and not line.startswith('#')}
    assert keys <= known, f'not rosdep keys: {sorted(keys - known)}'


def test_the_readmes_pip_line_pins_what_the_lock_pins():
    """The README's install into a colcon workspace names the lock's versions."""
    line = next(line for line in (ROOT / 'README.md').read_text().splitlines()
                if line.startswith('pip install '))
    pins = re.findall(r'([A-Za-z0-9_.-]+)==([0-9][^\s]*)', line)
    assert len(pins) >= 4, line
    lock = dict(re.findall(r'^([A-Za-z0-9_.-]+)==(\S+)', (ROOT / 'requirements.lock').read_text(),
                           re.M))
    assert {name: lock.get(name) for name, _ in pins} == dict(pins)
