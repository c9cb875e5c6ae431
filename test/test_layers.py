"""The package's layers, read from the imports of every module (README, Development
notes, Layout: core -> bag -> loop -> ros -> app): a layer imports only from the layers
before it, and nothing below ros/ loads rclpy, even indirectly."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / 'ul_inverse'
ORDER = ['core', 'bag', 'loop', 'ros', 'app']   # each may import those before it
ROS_PACKAGES = {'rclpy', 'rosidl_runtime_py', 'builtin_interfaces', 'sensor_msgs',
                'std_msgs', 'trajectory_msgs', 'visualization_msgs', 'geometry_msgs',
                'diagnostic_msgs', 'rosgraph_msgs', 'action_msgs', 'launch', 'launch_ros',
                'ul_inverse_interfaces'}
# (ament_index_python is not among them: a file lookup, which bag/schemas uses to find the
# installed .msg files when there is an index, and needs no middleware)


def modules(layer: str) -> list[Path]:
    return sorted((PACKAGE / layer).rglob('*.py'))


def imported(path: Path) -> set[str]:
    """Dotted names this module imports (relative ones made absolute), at any depth."""
    parts = list(path.relative_to(PACKAGE.parent).with_suffix('').parts)
    package = parts[:-1] if parts[-1] != '__init__' else parts[:-1]
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                mod = '.'.join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ''
            names.add(mod)
            names.update(f'{mod}.{a.name}' for a in node.names)
    return names


@pytest.mark.parametrize('layer', ORDER)
def test_a_layer_imports_only_from_the_layers_before_it(layer):
    later = ORDER[ORDER.index(layer) + 1:]
    wrong = []
    for path in modules(layer):
        for name in imported(path):
            top = name.split('.')
            if top[0] == 'ul_inverse' and len(top) > 1 and top[1] in later:
                wrong.append(f'{path.relative_to(PACKAGE)} imports {name}')
    assert not wrong, wrong


@pytest.mark.parametrize('layer', ['core', 'bag', 'loop'])
def test_no_module_below_ros_imports_ros(layer):
    wrong = [f'{path.relative_to(PACKAGE)} imports {name}'
             for path in modules(layer) for name in imported(path)
             if name.split('.')[0] in ROS_PACKAGES]
    assert not wrong, wrong


def test_every_module_of_ros_is_ros_adaptation():
    """ros/ holds only what needs ROS: each of its modules imports a ROS package, or builds
    on another module of ros/ (a node's parts: feedforward_goals is the node's goal intake)."""
    def ros(name: str) -> bool:
        return name.split('.')[0] in ROS_PACKAGES or name.startswith('ul_inverse.ros.')
    lone = [str(path.relative_to(PACKAGE)) for path in modules('ros')
            if path.name != '__init__.py' and not any(ros(n) for n in imported(path))]
    assert not lone, lone


def test_importing_every_module_below_ros_loads_no_rclpy():
    """Also what they import in turn (the static check above sees only each file)."""
    names = ['.'.join(p.relative_to(PACKAGE.parent).with_suffix('').parts).removesuffix('.__init__')
             for layer in ('core', 'bag', 'loop') for p in modules(layer)]
    code = ('import importlib, sys\n'
            f'for name in {names!r}:\n'
            '    importlib.import_module(name)\n'
            'print(sorted(m for m in sys.modules if m.split(".")[0] in '
            f'{sorted(ROS_PACKAGES)!r}))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd=PACKAGE.parent, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert len(names) > 40
    assert out.stdout.strip() == '[]', out.stdout
