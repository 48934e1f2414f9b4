"""Build and install the node's interface package ``nav2_msgs`` (Nav2's ``ComputePathToPose``
action) where the real ``nav2_msgs`` is not installed.

``python -m uav_planner.tools.interfaces`` (``make setup`` runs it; so does ``uav-planner-interfaces``)
does, with the Python that will run the node:

1. nothing when ``nav2_msgs.action.ComputePathToPose`` already imports (a Nav2 install, or an
   earlier build) unless ``--force``;
2. checks the build tools: ``cmake`` and ``ninja`` (the pip wheels) and the rosidl / ament CMake
   packages of the ``ros-jazzy-*`` wheels (the ``[interfaces]`` extra); what is missing is named,
   with the ``pip install`` line that brings it;
3. repairs the wheels' exported CMake files: they name the include folders of the interpreter the
   wheels were built with (``/opt/python/cp3XY-cp3XY/include/python3.X`` and its numpy), which do
   not exist here; each such path is replaced by this interpreter's (only files that hold one are
   rewritten, once);
4. configures, builds and installs ``uav_planner/interfaces/nav2_msgs`` (shipped with the package)
   with CMake into this Python's prefix (``sys.prefix``: the virtual environment, where the
   ``ros-jazzy-*`` wheels put their own libraries, so nothing else is needed at run time);
5. imports the action in a new process to prove it works.

``--check`` only says whether the action type imports; ``--repair-cmake`` only does step 3 (for
a colcon workspace that builds the package itself: docs/install.md).

The definition is Nav2 Jazzy's, byte for byte (``uav_planner/interfaces/nav2_msgs/NOTICE``): same
package, type and field names, so the type hashes are Nav2's and a Nav2 client talks to the node.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

__all__ = ["ACTION", "PACKAGE_DIR", "BuildError", "available", "build", "fix_cmake_paths", "main"]

PACKAGE_DIR = Path(__file__).resolve().parents[1] / "interfaces" / "nav2_msgs"
"""The interface package's sources (installed with ``uav_planner``)."""

ACTION = "nav2_msgs/action/ComputePathToPose"
"""The action type the node serves."""

_IMPORT = "from nav2_msgs.action import ComputePathToPose"

EXTRA = "uav-planner[interfaces]"
"""The extra that brings the build tools (pinned in ``pyproject.toml``)."""

_CMAKE_PACKAGES = ("ament_cmake", "rosidl_default_generators", "rosidl_core_generators", "ament_cmake_ros",
                   "python_cmake_module", "ament_cmake_gmock", "action_msgs", "nav_msgs", "geometry_msgs")
"""CMake packages the build finds (``share/<name>/cmake`` under the prefix), each from a ``ros-jazzy-*`` wheel."""

_BUILT_PY = re.compile(r"/opt/python/cp3\d+-cp3\d+/include/python3\.\d+")
_BUILT_NUMPY = re.compile(r"/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/(?:_core|core)/include")


class BuildError(RuntimeError):
    """The interface package could not be built; the message says why and what to do."""


def available(python: str | None = None) -> bool:
    """True when ``from nav2_msgs.action import ComputePathToPose`` works in a new process of ``python``."""
    r = subprocess.run([python or sys.executable, "-c", _IMPORT], capture_output=True, text=True,
                       env=_child_env())
    return r.returncode == 0


def _child_env() -> dict[str, str]:
    """This environment for a child Python (the ROS wheels' bootstrap runs again in it: it sets the
    library path of that interpreter's prefix)."""
    env = dict(os.environ)
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    return env


def _tool(name: str) -> str | None:
    """``name`` next to this interpreter (a pip wheel's script), else on ``PATH``."""
    here = Path(sys.executable).parent / name
    return str(here) if here.is_file() and os.access(here, os.X_OK) else shutil.which(name)


def missing_tools(prefix: Path) -> list[str]:
    """What the build needs and this environment lacks (empty: everything is there)."""
    out = [f"the {t} program" for t in ("cmake", "ninja") if _tool(t) is None]
    out += [f"the CMake package {p} (share/{p}/cmake under {prefix})" for p in _CMAKE_PACKAGES
            if not (prefix / "share" / p / "cmake").is_dir()]
    try:
        import numpy  # noqa: F401 - rosidl_generator_py builds against numpy's headers
    except ImportError:
        out.append("numpy")
    try:
        import catkin_pkg  # noqa: F401 - ament_cmake reads package.xml with it
    except ImportError:
        out.append("the catkin_pkg Python package")
    return out


def fix_cmake_paths(prefix: Path) -> list[Path]:
    """Replace the wheels' build-time interpreter include folders in ``prefix/share/**/*.cmake`` by
    this interpreter's (CMake refuses an imported target whose include folder does not exist).

    Returns:
        The files that were rewritten (none when nothing needed it: running it again changes nothing).
    """
    import numpy

    py_inc = sysconfig.get_paths()["include"]
    np_inc = numpy.get_include()
    changed = []
    for f in sorted((prefix / "share").glob("**/*.cmake")):
        try:
            text = f.read_text()
        except (OSError, UnicodeDecodeError):
            continue
        if "/opt/python/cp3" not in text:
            continue
        new = _BUILT_PY.sub(py_inc, _BUILT_NUMPY.sub(np_inc, text))
        if new != text:
            f.write_text(new)
            changed.append(f)
    return changed


def _run(cmd: list[str], log: list[str], env: dict[str, str], cwd: Path) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd)
    log.append(f"$ {' '.join(cmd)}\n{r.stdout}{r.stderr}")
    if r.returncode != 0:
        tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-40:])
        msg = f"{cmd[0]} {' '.join(cmd[1:3])} ... failed (exit {r.returncode}):\n{tail}"
        raise BuildError(msg)


def build(prefix: Path | None = None, *, force: bool = False, jobs: int = 2, verbose: bool = False) -> str:
    """Build and install the interface package into ``prefix`` (default: this Python's ``sys.prefix``).

    Args:
        prefix: the install prefix; it must also hold the ``ros-jazzy-*`` wheels (they are found there).
        force: build even when ``nav2_msgs`` already imports.
        jobs: parallel build jobs.
        verbose: print the build's output.

    Returns:
        What was done, in one line.

    Raises:
        BuildError: a tool is missing, or a step failed (its output's end in the message).
    """
    prefix = Path(prefix or sys.prefix).resolve()
    if not force and available():
        return f"{ACTION} is importable already: nothing to build"
    missing = missing_tools(prefix)
    if missing:
        msg = ("cannot build the nav2_msgs interface package: missing " + "; ".join(missing)
               + f". Install the build tools with: {sys.executable} -m pip install '{EXTRA}' "
               "(in a checkout: pip install -e '.[interfaces]'; make setup does this)")
        raise BuildError(msg)
    t0 = time.monotonic()
    fixed = fix_cmake_paths(prefix)
    env = _child_env()
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["CMAKE_PREFIX_PATH"] = os.pathsep.join([str(prefix), *filter(None, [env.get("CMAKE_PREFIX_PATH")])])
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([str(prefix), *filter(None, [env.get("AMENT_PREFIX_PATH")])])
    log: list[str] = []
    with tempfile.TemporaryDirectory(prefix="nav2_msgs_build_") as tmp:
        src = Path(tmp) / "nav2_msgs"
        shutil.copytree(PACKAGE_DIR, src)
        bld = Path(tmp) / "build"
        cmake = _tool("cmake")
        assert cmake is not None
        try:
            _run([cmake, "-S", str(src), "-B", str(bld), "-G", "Ninja", f"-DCMAKE_MAKE_PROGRAM={_tool('ninja')}",
                  f"-DCMAKE_INSTALL_PREFIX={prefix}", f"-DPython3_EXECUTABLE={sys.executable}",
                  "-DBUILD_TESTING=OFF", "-DCMAKE_BUILD_TYPE=Release", "-Wno-dev"], log, env, Path(tmp))
            _run([cmake, "--build", str(bld), "-j", str(max(1, jobs))], log, env, Path(tmp))
            _run([cmake, "--install", str(bld)], log, env, Path(tmp))
        finally:
            if verbose:
                print("\n".join(log))
    if not available():
        msg = (f"nav2_msgs was built and installed into {prefix}, but {ACTION} does not import with "
               f"{sys.executable}; is that the prefix of this Python?")
        raise BuildError(msg)
    return (f"built and installed nav2_msgs (ComputePathToPose) into {prefix} in {time.monotonic() - t0:.1f} s"
            + (f" ({len(fixed)} CMake file(s) of the ROS wheels repaired first)" if fixed else ""))


def main(argv: list[str] | None = None) -> int:
    """Command line: build when needed; 0 on success (or nothing to do), 1 with the reason otherwise."""
    ap = argparse.ArgumentParser(prog="python -m uav_planner.tools.interfaces",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--force", action="store_true", help="build even when nav2_msgs already imports")
    ap.add_argument("--check", action="store_true", help="only say whether the action type imports (exit 0) or not "
                    "(exit 1)")
    ap.add_argument("--repair-cmake", action="store_true", help="only repair the ROS wheels' CMake files under this "
                    "Python's prefix (step 3), for a colcon build of the package in a workspace")
    ap.add_argument("--jobs", type=int, default=2, help="parallel build jobs (default: %(default)s)")
    ap.add_argument("--verbose", action="store_true", help="print CMake's output")
    a = ap.parse_args(argv)
    if a.repair_cmake:
        fixed = fix_cmake_paths(Path(sys.prefix))
        print(f"uav_planner interfaces: {len(fixed)} CMake file(s) under {sys.prefix} repaired")
        return 0
    if a.check:
        ok = available()
        print(f"{ACTION}: {'importable' if ok else 'not importable'} with {sys.executable}")
        return 0 if ok else 1
    try:
        print(f"uav_planner interfaces: {build(force=a.force, jobs=a.jobs, verbose=a.verbose)}")
    except BuildError as exc:
        print(f"uav_planner interfaces: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
