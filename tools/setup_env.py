#!/usr/bin/env python3
"""Create or refresh the project environment in ``.venv/`` (idempotent).

Runs with the system ``python3`` (standard library only). Steps, each skipped when its
inputs are unchanged since the last successful run (fingerprints in ``.venv/.geograsp/``):

1. check Python 3.11 and the system tools (cmake, a C and a C++ compiler, Node.js and npm);
   missing tools are installed with apt-get when running as root, otherwise the
   Debian packages to install are named;
2. create ``.venv`` and install the pinned wheels of ``requirements.txt``;
3. rewrite the build-machine include paths that the ROS wheels' exported CMake
   targets carry (``/opt/python/cp311-cp311/...``) to this interpreter's;
4. generate and install the interface packages into ``.venv`` with CMake: ``grasp_msgs`` and
   ``tf2_msgs`` (ROS's TFMessage, which no wheel provides);
5. install the ament_python packages in editable mode (console scripts in ``.venv/bin``);
6. compile the per-step kernels (every ``*_kernels.py`` module's ``warm_up()``: numba, cached on
   disk), so that no node pays the compile when it starts, and the packages' bytecode (every node
   process imports them, and ``PYTHONDONTWRITEBYTECODE`` would have each compile them anew);
7. install Foxglove's MCAP reader and ROS 2 message parser (``tools/foxglove_reader``, ``npm ci``),
   with which the suite reads recordings as Foxglove does;
8. install colcon into its own environment (``.venv-colcon``, ``requirements-colcon.txt``) for the
   suite's colcon build test.

Each step that runs prints a line when it starts and its time when done; with nothing to do,
nothing is printed. ``--quiet`` hides the steps' own output (pip, CMake), not these lines.

Usage: ``python3 tools/setup_env.py [--force] [--quiet]``.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv"
VENV_PYTHON = VENV / "bin" / "python"
STAMPS = VENV / ".geograsp"
BUILD = ROOT / "build"
REQUIREMENTS = ROOT / "requirements.txt"
INTERFACE_PACKAGES = ("tf2_msgs", "grasp_msgs")  # built in this order by CMake into .venv
PYTHON_PACKAGES = (
    "geograsp_core",
    "geograsp_ros",
    "sarcos_sim",
    "optotrak_bridge",
    "ir_proximity",
    "geograsp_controller",
    "geograsp_recorder",
    "geograsp_bringup",
    "geograsp_testing",
    "geograsp_evaluation",
)  # in dependency order
REQUIRED_PYTHON = (3, 11)
# tool -> Debian package providing it
SYSTEM_TOOLS = {
    "cmake": "cmake",
    "cc": "gcc",
    "c++": "g++",
    "make": "make",
    "node": "nodejs",
    "npm": "npm",
}


class SetupError(RuntimeError):
    """The environment cannot be set up; the message says what to do."""


def _log(msg: str, quiet: bool) -> None:
    if not quiet:
        print(f"[setup] {msg}", flush=True)


@contextlib.contextmanager
def _step(what: str, detail: str = ""):
    """Print that a set-up step starts, then how long it took.

    Always: a first set-up takes minutes.
    """
    print(f"[setup] {what}" + (f" ({detail})" if detail else "") + " ...", flush=True)
    start = time.monotonic()
    yield
    print(f"[setup] {what}: done in {time.monotonic() - start:.1f} s", flush=True)


def _fingerprint(paths: list[Path]) -> str:
    digest = hashlib.sha256()
    for path in sorted(paths):
        digest.update(str(path.relative_to(ROOT)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _files_under(directory: Path, patterns: tuple[str, ...]) -> list[Path]:
    found: list[Path] = []
    for pattern in patterns:
        found.extend(p for p in directory.rglob(pattern) if p.is_file())
    return found


def _stamp_matches(name: str, value: str) -> bool:
    stamp = STAMPS / name
    return stamp.is_file() and stamp.read_text() == value


def _write_stamp(name: str, value: str) -> None:
    STAMPS.mkdir(parents=True, exist_ok=True)
    (STAMPS / name).write_text(value)


def _run(cmd: list[str], quiet: bool, **kwargs) -> None:
    if quiet:
        result = subprocess.run(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kwargs
        )
        if result.returncode != 0:
            sys.stderr.write(result.stdout[-6000:])
            raise SetupError(f"command failed ({result.returncode}): {' '.join(cmd)}")
    else:
        result = subprocess.run(cmd, **kwargs)
        if result.returncode != 0:
            raise SetupError(f"command failed ({result.returncode}): {' '.join(cmd)}")


def check_python() -> None:
    if sys.version_info[:2] != REQUIRED_PYTHON:
        raise SetupError(
            f"Python {REQUIRED_PYTHON[0]}.{REQUIRED_PYTHON[1]} is required (the ROS 2 Jazzy wheels"
            f" are built for cp311); this is {sys.version.split()[0]} at {sys.executable}. Run the"
            " command with python3.11."
        )


def ensure_system_tools(quiet: bool) -> None:
    missing = {tool: pkg for tool, pkg in SYSTEM_TOOLS.items() if shutil.which(tool) is None}
    if not missing:
        return
    packages = sorted(set(missing.values()))
    if os.geteuid() == 0 and shutil.which("apt-get"):
        print(
            f"[setup] installing missing system tools {sorted(missing)} with apt-get:"
            f" {' '.join(packages)}",
            flush=True,
        )
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        _run(["apt-get", "update"], quiet, env=env)
        _run(["apt-get", "install", "-y", "--no-install-recommends", *packages], quiet, env=env)
        still = [tool for tool in missing if shutil.which(tool) is None]
        if still:
            raise SetupError(f"apt-get ran but these tools are still missing: {still}")
        return
    raise SetupError(
        f"missing system tools {sorted(missing)}. Install the Debian packages: "
        f"sudo apt-get install {' '.join(packages)}"
    )


def ensure_venv(quiet: bool) -> None:
    if not VENV_PYTHON.exists():
        with _step(f"creating {VENV}"):
            _run([sys.executable, "-m", "venv", str(VENV)], quiet)
    fingerprint = _fingerprint([REQUIREMENTS])
    if _stamp_matches("requirements", fingerprint):
        return
    with _step(
        "installing the pinned Python dependencies",
        "requirements.txt; a first time takes a few minutes",
    ):
        _run(
            [
                str(VENV_PYTHON),
                "-m",
                "pip",
                "install",
                "--disable-pip-version-check",
                "-q",
                "-r",
                str(REQUIREMENTS),
            ],
            quiet,
        )
    _write_stamp("requirements", fingerprint)
    # New wheels may have brought new CMake exports and changed the interfaces' inputs.
    for name in ("cmake-paths", *INTERFACE_PACKAGES):
        (STAMPS / name).unlink(missing_ok=True)


def rewrite_cmake_include_paths(quiet: bool) -> None:
    """Point the wheels' exported CMake include paths at this venv's interpreter."""
    if _stamp_matches("cmake-paths", "done"):
        return
    query = (
        "import sysconfig, numpy; print(sysconfig.get_paths()['include']); "
        "print(sysconfig.get_paths()['purelib']); print(numpy.get_include())"
    )
    out = subprocess.run(
        [str(VENV_PYTHON), "-c", query], check=True, capture_output=True, text=True
    ).stdout.split()
    py_include, site_packages, numpy_include = out
    replacements = {
        "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include": numpy_include,
        "/opt/python/cp311-cp311/include/python3.11": py_include,
        "/opt/python/cp311-cp311/lib/python3.11/site-packages": site_packages,
    }
    changed = 0
    print("[setup] rewriting the ROS wheels' build-machine include paths", flush=True)
    for cmake_file in (VENV / "share").glob("*/cmake/*.cmake"):
        text = cmake_file.read_text()
        if "/opt/python/" not in text:
            continue
        for old, new in replacements.items():
            text = text.replace(old, new)
        cmake_file.write_text(text)
        changed += 1
    _log(f"rewrote build-machine include paths in {changed} CMake export files", quiet)
    _write_stamp("cmake-paths", "done")


def _interface_fingerprint(name: str) -> str:
    return _fingerprint(
        _files_under(ROOT / "packages" / name, ("*.msg", "*.srv", "CMakeLists.txt", "package.xml"))
    )


def build_interfaces(quiet: bool) -> None:
    """Build each interface package whose inputs changed since its last build."""
    for name in INTERFACE_PACKAGES:
        fingerprint = _interface_fingerprint(name)
        if _stamp_matches(name, fingerprint):
            continue
        with _step(f"building the {name} interfaces into .venv", "CMake, about a minute"):
            _build_interface(name, quiet)
        _write_stamp(name, fingerprint)


def _build_interface(name: str, quiet: bool) -> None:
    build_dir = BUILD / name
    if build_dir.exists():
        shutil.rmtree(build_dir)
    build_dir.mkdir(parents=True)
    env = dict(
        os.environ,
        AMENT_PREFIX_PATH=str(VENV),
        CMAKE_PREFIX_PATH=str(VENV),
        PATH=f"{VENV / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}",
    )
    _run(
        [
            "cmake",
            str(ROOT / "packages" / name),
            f"-DCMAKE_INSTALL_PREFIX={VENV}",
            f"-DPython3_EXECUTABLE={VENV_PYTHON}",
            "-DBUILD_TESTING=OFF",
            "-DCMAKE_BUILD_TYPE=Release",
        ],
        quiet,
        cwd=build_dir,
        env=env,
    )
    _run(["make", f"-j{os.cpu_count() or 2}", "install"], quiet, cwd=build_dir, env=env)
    check = subprocess.run(
        [str(VENV_PYTHON), "-c", f"import {name}.msg"],
        capture_output=True,
        text=True,
        env={"PATH": os.environ.get("PATH", "")},
    )
    if check.returncode != 0:
        raise SetupError(f"{name} built but does not import:\n{check.stderr[-3000:]}")


def install_python_packages(quiet: bool) -> None:
    fingerprint = _python_package_fingerprint()
    if _stamp_matches("python-packages", fingerprint):
        return
    args = [
        str(VENV_PYTHON),
        "-m",
        "pip",
        "install",
        "--disable-pip-version-check",
        "-q",
        "--no-deps",
        "--no-build-isolation",
    ]
    for name in PYTHON_PACKAGES:
        args += ["-e", str(ROOT / "packages" / name)]
    with _step("installing the ament_python packages (editable)"):
        _run(args, quiet)
    _write_stamp("python-packages", fingerprint)


def _kernel_modules() -> list[tuple[str, Path]]:
    """Return (module name, file) of every compiled-kernel module of the packages."""
    found = []
    for name in PYTHON_PACKAGES:
        for path in sorted((ROOT / "packages" / name / name).glob("*_kernels.py")):
            found.append((f"{name}.{path.stem}", path))
    return found


def compile_kernels(quiet: bool) -> None:
    """Compile every kernel into numba's on-disk cache, so nodes start without it."""
    modules = _kernel_modules()
    fingerprint = _fingerprint([path for _, path in modules] + [REQUIREMENTS])
    if _stamp_matches("kernels", fingerprint) and _kernel_cache_present(modules):
        return
    script = (
        "import importlib, sys\n"
        "for name in sys.argv[1:]:\n"
        "    importlib.import_module(name).warm_up()\n"
    )
    # numba validates a kernel's cache by its own file only: a changed kernel that another
    # module's kernel calls would leave the caller's stale code in place, so start clean
    for _, path in modules:
        for stale in (path.parent / "__pycache__").glob(f"{path.stem}.*.nb[ic]"):
            stale.unlink()
    with _step(
        f"compiling the {len(modules)} kernel modules",
        "numba, cached on disk; about half a minute",
    ):
        _run([str(VENV_PYTHON), "-c", script, *[name for name, _ in modules]], quiet, cwd=ROOT)
    _write_stamp("kernels", fingerprint)


def _package_sources() -> list[Path]:
    return [
        p
        for name in PYTHON_PACKAGES
        for p in (ROOT / "packages" / name).rglob("*.py")
        if "__pycache__" not in p.parts
    ]


def compile_bytecode(quiet: bool) -> None:
    """Write the packages' bytecode, so that node processes import it instead of compiling."""
    fingerprint = _fingerprint(_package_sources())
    if _stamp_matches("bytecode", fingerprint):
        return
    with _step("compiling the packages' bytecode"):
        folders = [str(ROOT / "packages" / name / name) for name in PYTHON_PACKAGES]
        _run([str(VENV_PYTHON), "-m", "compileall", "-q", "-j", "0", *folders], quiet, cwd=ROOT)
    _write_stamp("bytecode", fingerprint)


def _kernel_cache_present(modules: list[tuple[str, Path]]) -> bool:
    """Every kernel module has cache index files next to it (a fresh clone has none)."""
    return all(
        any((path.parent / "__pycache__").glob(f"{path.stem}.*.nbi")) for _, path in modules
    )


FOXGLOVE_READER = ROOT / "tools" / "foxglove_reader"


def _foxglove_reader_fingerprint() -> str:
    return _fingerprint([FOXGLOVE_READER / "package.json", FOXGLOVE_READER / "package-lock.json"])


def _foxglove_reader_current() -> bool:
    return (
        _stamp_matches("foxglove-reader", _foxglove_reader_fingerprint())
        and (FOXGLOVE_READER / "node_modules").is_dir()
    )


def install_foxglove_reader(quiet: bool) -> None:
    """Install Foxglove's own MCAP reader and ROS 2 message parser (npm, pinned).

    Foxglove's own MCAP reader and ROS 2 message parser (npm, pinned by package-lock.json), with
    which the suite reads recordings as Foxglove does.
    """
    if _foxglove_reader_current():
        return
    with _step("installing Foxglove's MCAP reader and message parser (npm ci)"):
        _run(
            ["npm", "ci", "--no-audit", "--no-fund", "--ignore-scripts"],
            quiet,
            cwd=FOXGLOVE_READER,
        )
    _write_stamp("foxglove-reader", _foxglove_reader_fingerprint())


COLCON_VENV = ROOT / ".venv-colcon"
COLCON_REQUIREMENTS = ROOT / "requirements-colcon.txt"


def _colcon_current() -> bool:
    return (
        _stamp_matches("colcon", _fingerprint([COLCON_REQUIREMENTS]))
        and (COLCON_VENV / "bin" / "colcon").exists()
    )


def install_colcon(quiet: bool) -> None:
    """Install colcon in its own environment (``.venv-colcon``, ``requirements-colcon.txt``).

    colcon-core needs an older setuptools than the ROS wheels' environment pins.
    """
    if _colcon_current():
        return
    with _step("installing colcon into .venv-colcon", "for the colcon build test"):
        if not (COLCON_VENV / "bin" / "python").exists():
            _run([sys.executable, "-m", "venv", str(COLCON_VENV)], quiet)
        _run(
            [
                str(COLCON_VENV / "bin" / "python"),
                "-m",
                "pip",
                "install",
                "--disable-pip-version-check",
                "-q",
                "-r",
                str(COLCON_REQUIREMENTS),
            ],
            quiet,
        )
    _write_stamp("colcon", _fingerprint([COLCON_REQUIREMENTS]))


def pending_steps() -> list[str]:
    """Names of the steps a set-up run would do now (empty when the environment is up to date)."""
    steps = []
    if not VENV_PYTHON.exists():
        return [
            "venv",
            "requirements",
            "cmake-paths",
            *INTERFACE_PACKAGES,
            "python-packages",
            "kernels",
            "bytecode",
            "foxglove-reader",
            "colcon",
        ]
    if not _stamp_matches("requirements", _fingerprint([REQUIREMENTS])):
        steps.append("requirements")
    if not _stamp_matches("cmake-paths", "done"):
        steps.append("cmake-paths")
    steps += [
        name
        for name in INTERFACE_PACKAGES
        if not _stamp_matches(name, _interface_fingerprint(name))
    ]
    if not _stamp_matches("python-packages", _python_package_fingerprint()):
        steps.append("python-packages")
    modules = _kernel_modules()
    if not (
        _stamp_matches("kernels", _fingerprint([path for _, path in modules] + [REQUIREMENTS]))
        and _kernel_cache_present(modules)
    ):
        steps.append("kernels")
    if not _stamp_matches("bytecode", _fingerprint(_package_sources())):
        steps.append("bytecode")
    if not _foxglove_reader_current():
        steps.append("foxglove-reader")
    if not _colcon_current():
        steps.append("colcon")
    return steps


def _python_package_fingerprint() -> str:
    inputs = [
        ROOT / "packages" / name / f
        for name in PYTHON_PACKAGES
        for f in ("setup.py", "setup.cfg", "package.xml")
    ]
    return _fingerprint([p for p in inputs if p.exists()])


def setup(force: bool = False, quiet: bool = False) -> float:
    """Bring ``.venv`` up to date.

    Returns the seconds taken. Raises SetupError.
    """
    start = time.monotonic()
    check_python()
    if force and STAMPS.exists():
        shutil.rmtree(STAMPS)
    ensure_system_tools(quiet)
    ensure_venv(quiet)
    rewrite_cmake_include_paths(quiet)
    build_interfaces(quiet)
    install_python_packages(quiet)
    compile_kernels(quiet)
    compile_bytecode(quiet)
    install_foxglove_reader(quiet)
    install_colcon(quiet)
    return time.monotonic() - start


def run_inside_venv(script: str | Path, name: str) -> None:
    """Set up .venv if needed and re-execute ``script`` (with this process's arguments) in it.

    Returns at once when already inside .venv; exits 2 naming ``name`` when the set-up fails.
    The entry scripts (run.py, geograsp) start with the system python3 and call this first.
    """
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    try:
        setup(quiet=True)
    except SetupError as exc:
        print(f"{name}: environment set-up failed: {exc}", file=sys.stderr)
        sys.exit(2)
    path = str(Path(script).resolve())
    os.execv(str(VENV_PYTHON), [str(VENV_PYTHON), path, *sys.argv[1:]])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--force", action="store_true", help="redo every step even if its inputs are unchanged"
    )
    parser.add_argument("--quiet", action="store_true", help="print only errors")
    parser.add_argument(
        "--check",
        action="store_true",
        help="only list the steps a set-up run would do; exit 1 if there are any",
    )
    args = parser.parse_args(argv)
    if args.check:
        steps = pending_steps()
        print("up to date" if not steps else "pending: " + ", ".join(steps))
        return 1 if steps else 0
    try:
        took = setup(force=args.force, quiet=args.quiet)
    except SetupError as exc:
        print(f"[setup] error: {exc}", file=sys.stderr)
        return 2
    _log(f"environment ready in {took:.1f} s: {VENV}", args.quiet)
    return 0


if __name__ == "__main__":
    sys.exit(main())
