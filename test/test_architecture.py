"""The package layering, derived from the source: plants and bag -> control -> scenario ->
channel -> master/slave -> runs -> bringup -> analysis. No import points upward or sideways
between the two stations, no module-level import circle, teleop_bag is a library of its own
(no teleop package, no ROS runtime), teleop_runs is ROS-free, every module of teleop_bringup
sits in a concern subpackage, and each package.xml declares exactly the teleop packages (and
the third-party ones) that the package's modules import."""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
LAYERS = {"teleop_plants": 0, "teleop_bag": 0, "teleop_control": 1, "teleop_scenario": 2,
          "teleop_channel": 3, "teleop_master": 4, "teleop_slave": 4, "teleop_runs": 5,
          "teleop_bringup": 6, "teleop_analysis": 7}
# import name -> rosdep key of the package.xml
THIRD_PARTY = {"numpy": "python3-numpy", "yaml": "python3-yaml", "matplotlib": "python3-matplotlib",
               "mcap": "python3-mcap", "mcap_ros2": "python3-mcap-ros2-support",
               "rclpy": "rclpy", "std_msgs": "std_msgs", "sensor_msgs": "sensor_msgs",
               "geometry_msgs": "geometry_msgs", "rosgraph_msgs": "rosgraph_msgs",
               "builtin_interfaces": "builtin_interfaces", "rosbags": "python3-rosbags",
               "ament_index_python": "ament_index_python", "foxglove": "python3-foxglove-sdk",
               "mujoco": "python3-mujoco", "scipy": "python3-scipy",
               "rosidl_runtime_py": "rosidl_runtime_py", "rcl_interfaces": "rcl_interfaces"}


def _modules():
    for pkg in LAYERS:
        for path in sorted((SRC / pkg / pkg).rglob("*.py")):
            rel = path.relative_to(SRC / pkg).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            yield pkg, ".".join(parts), path


def _imports(module: str, path: Path) -> set[str]:
    """Absolute names of every module imported anywhere in the file (lazy imports too)."""
    tree = ast.parse(path.read_text())
    out = set()
    is_pkg = path.name == "__init__.py"
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base[:len(base) - node.level + (1 if is_pkg else 0)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            out.add(name)
            out.update(f"{name}.{a.name}" for a in node.names)
    return out


MODULES = {mod: (pkg, path) for pkg, mod, path in _modules()}
GRAPH = {mod: {i for i in _imports(mod, path)} for mod, (pkg, path) in MODULES.items()}


def _from_names(imports: set[str], base: str) -> set[str]:
    """The names imported from ``base`` (a.b for `from a import b`)."""
    return {i[len(base) + 1:] for i in imports if i.startswith(base + ".")}


def _top(name: str) -> str:
    return name.split(".")[0]


def test_no_upward_or_sideways_import():
    bad = []
    for mod, imports in GRAPH.items():
        pkg = MODULES[mod][0]
        for name in imports:
            other = _top(name)
            if other in LAYERS and other != pkg and LAYERS[other] >= LAYERS[pkg]:
                bad.append(f"{mod} imports {name} ({other} is not below {pkg})")
    assert not bad, "\n".join(sorted(bad))


# what teleop_bag may import besides the standard library and itself (zstandard and lz4 are
# mcap's own dependencies, for its chunk compressions; ament_index_python is optional)
BAG_THIRD_PARTY = {"mcap", "numpy", "yaml", "zstandard", "lz4", "ament_index_python"}


def test_teleop_bag_imports_no_teleop_package():
    bad = []
    for mod, imports in GRAPH.items():
        if MODULES[mod][0] != "teleop_bag":
            continue
        for name in imports:
            top = _top(name)
            if top == "teleop_bag":
                continue
            if top.startswith("teleop") or (top not in sys.stdlib_module_names
                                            and top not in BAG_THIRD_PARTY):
                bad.append(f"{mod} imports {name}")
    assert not bad, "\n".join(sorted(bad))


ROS_RUNTIME = ("rclpy", "std_msgs", "sensor_msgs", "geometry_msgs", "rosgraph_msgs",
               "builtin_interfaces", "rosidl_runtime_py", "rcl_interfaces")


def test_teleop_runs_is_ros_free():
    """A run as data needs no ROS: no module of teleop_runs imports the ROS runtime, directly
    or through the packages below it (checked in a fresh interpreter)."""
    import subprocess
    direct = sorted(f"{mod} imports {name}" for mod, imports in GRAPH.items()
                    if MODULES[mod][0] == "teleop_runs"
                    for name in imports if _top(name) in ROS_RUNTIME)
    assert not direct, "\n".join(direct)
    mods = sorted(m for m, (pkg, _) in MODULES.items() if pkg == "teleop_runs")
    code = (f"import importlib, sys\nfor m in {mods!r}: importlib.import_module(m)\n"
            f"print(sorted({{n.split('.')[0] for n in sys.modules}} & set({ROS_RUNTIME!r})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True).stdout.strip()
    assert out == "[]", f"importing teleop_runs loads {out}"


def test_every_bringup_module_sits_in_a_concern_subpackage():
    loose = sorted(str(p.relative_to(SRC)) for p in (SRC / "teleop_bringup" /
                                                     "teleop_bringup").glob("*.py")
                   if p.name != "__init__.py")
    assert not loose, f"modules outside recorder/, launch/, view/, faults/: {loose}"


def test_no_import_circle():
    edges: dict[str, set[str]] = {}
    # keep only the most specific module an import names (a.b.c names a.b.c, not a.b)
    for mod, imps in GRAPH.items():
        named = set()
        for i in imps:
            while i and i not in MODULES:
                i = i.rpartition(".")[0]
            if i and i != mod:
                named.add(i)
        # `from pkg import sub` names the module pkg.sub, not pkg itself
        edges[mod] = {n for n in named if not any(o.startswith(n + ".") for o in named)
                      or not any(f"{n}.{a}" in named for a in _from_names(imps, n))}
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for n in sorted(edges[m]):
            if state.get(n) == 1:
                cycles.append(stack[stack.index(n):] + [n])
            elif n not in state:
                visit(n)
        stack.pop()
        state[m] = 2
    sys.setrecursionlimit(10000)
    for m in sorted(edges):
        if m not in state:
            visit(m)
    assert not cycles, "import circles: " + "; ".join(" -> ".join(c) for c in cycles)


@pytest.mark.parametrize("pkg", sorted(LAYERS))
def test_package_xml_lists_exactly_the_imports(pkg):
    xml = (SRC / pkg / "package.xml").read_text()
    declared = set(re.findall(r"<(?:exec_)?depend>([^<]+)</(?:exec_)?depend>", xml))
    used = set()
    for mod, imps in GRAPH.items():
        if MODULES[mod][0] != pkg:
            continue
        for name in imps:
            top = _top(name)
            if top in LAYERS and top != pkg:
                used.add(top)
            elif top in THIRD_PARTY:
                used.add(THIRD_PARTY[top])
    assert declared == used, (f"{pkg}/package.xml: missing {sorted(used - declared)}, "
                              f"not imported {sorted(declared - used)}")
