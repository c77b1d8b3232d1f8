"""The package layout's rules: each package imports only downwards.

geograsp_core (no ROS) <- geograsp_ros (what nodes share) <- the simulator, the sensors, the
controller and the recorder <- the bring-up (runner, CLI) <- the test harness and the evaluation.
The simulator and the sensors never import the controller.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGES = Path(__file__).resolve().parent.parent / "packages"
# package -> the first-party packages it may import
ALLOWED = {
    "geograsp_core": set(),
    "geograsp_ros": {"geograsp_core"},
    "sarcos_sim": {"geograsp_core", "geograsp_ros"},
    "optotrak_bridge": {"geograsp_core", "geograsp_ros"},
    "ir_proximity": {"geograsp_core", "geograsp_ros"},
    "geograsp_controller": {"geograsp_core", "geograsp_ros"},
    "geograsp_recorder": {"geograsp_core", "geograsp_ros"},
    "geograsp_bringup": {
        "geograsp_core",
        "geograsp_ros",
        "geograsp_controller",
        "geograsp_recorder",
    },
    "geograsp_testing": {"geograsp_core", "geograsp_ros", "geograsp_bringup"},
    "geograsp_evaluation": {
        "geograsp_core",
        "geograsp_ros",
        "geograsp_controller",
        "sarcos_sim",
        "optotrak_bridge",
        "ir_proximity",
        "geograsp_bringup",
    },
}
ROS_MODULES = (
    "rclpy",
    "grasp_msgs",
    "std_msgs",
    "sensor_msgs",
    "geometry_msgs",
    "trajectory_msgs",
    "rosgraph_msgs",
    "builtin_interfaces",
    "tf2_msgs",
    "visualization_msgs",
)


def _imports(path: Path) -> set[str]:
    """Top-level names of the absolute imports in ``path``.

    Relative imports stay inside the package.
    """
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def _sources(package: str) -> list[Path]:
    return sorted((PACKAGES / package / package).rglob("*.py"))


def test_every_package_is_known_to_the_rules():
    """Every package is known to the rules.

    Pass: every Python package under packages/ has an entry in ALLOWED (a new one must choose its
    layer).
    """
    found = {p.name for p in PACKAGES.iterdir() if (p / p.name / "__init__.py").is_file()}
    assert found == set(ALLOWED), found ^ set(ALLOWED)


def test_packages_import_only_downwards():
    """Packages import only downwards.

    Pass: no module imports a first-party package above its own layer; in particular nothing in the
    simulator or the sensor packages imports geograsp_controller.
    """
    wrong = []
    for package, allowed in ALLOWED.items():
        for path in _sources(package):
            for name in _imports(path) & set(ALLOWED):
                if name != package and name not in allowed:
                    wrong.append(f"{path.relative_to(PACKAGES)} imports {name}")
    assert not wrong, "\n".join(wrong)


def test_geograsp_core_has_no_ros_import():
    """Pass: no module of geograsp_core imports rclpy or a ROS message package."""
    wrong = [
        f"{path.relative_to(PACKAGES)} imports {name}"
        for path in _sources("geograsp_core")
        for name in _imports(path) & set(ROS_MODULES)
    ]
    assert not wrong, "\n".join(wrong)


def _arm_loaded_by_default(path: Path) -> list[str]:
    """Functions of ``path`` that load the arm YAML when the caller left the arm out.

    The functions of ``path`` with a parameter ``ArmModel | None = None`` that call
    ``load_arm_model`` (they would read the arm YAML when the caller left the arm out).
    """
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        args = node.args
        positional = args.posonlyargs + args.args
        pairs = list(zip(positional[len(positional) - len(args.defaults):], args.defaults))
        pairs += [(a, d) for a, d in zip(args.kwonlyargs, args.kw_defaults) if d is not None]
        loads = any(
            isinstance(n, ast.Call)
            and getattr(n.func, "id", getattr(n.func, "attr", "")) == "load_arm_model"
            for n in ast.walk(node)
        )
        for arg, default in pairs if loads else []:
            annotation = ast.unparse(arg.annotation) if arg.annotation is not None else ""
            if (
                "ArmModel" in annotation
                and isinstance(default, ast.Constant)
                and default.value is None
            ):
                found.append(
                    f"{path.relative_to(PACKAGES)}:{node.lineno} {node.name}({arg.arg}=None)"
                )
    return found


def test_library_functions_take_the_arm_from_their_caller():
    """Library functions take the arm from their caller.

    Pass: no function of the algorithm packages has an optional arm model that it would load from
    the arm YAML when left out: a caller always passes the arm it means (no function reads a file
    unless asked to).
    """
    wrong = [
        hit
        for package in (
            "geograsp_core",
            "geograsp_controller",
            "sarcos_sim",
            "optotrak_bridge",
            "ir_proximity",
            "geograsp_evaluation",
        )
        for path in _sources(package)
        for hit in _arm_loaded_by_default(path)
    ]
    assert not wrong, "\n".join(wrong)


MAX_CLASS_LINES = 400  # docs/architecture.md, "Size": a class this long holds more than one job
MAX_FUNCTION_LINES = 80


def test_no_class_or_function_in_the_packages_outgrows_its_limit():
    """No class or function in the packages outgrows its limit.

    Pass: in every package's sources (not its tests) each class spans at most 400 lines and each
    function or method at most 80, decorators and docstrings included.
    """
    too_long = []
    paths = [path for package in sorted(ALLOWED) for path in _sources(package)]
    assert len(paths) > 100  # every package's sources are read
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text())):
            limit = (
                MAX_CLASS_LINES
                if isinstance(node, ast.ClassDef)
                else MAX_FUNCTION_LINES
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
                else None
            )
            if limit is None:
                continue
            first = min([node.lineno] + [d.lineno for d in node.decorator_list])
            lines = node.end_lineno - first + 1
            if lines > limit:
                too_long.append(
                    f"{path.relative_to(PACKAGES)}:{node.lineno} {node.name}: {lines} > {limit}"
                )
    assert not too_long, "\n".join(too_long)
