"""The package installs and starts the way ROS 2 users install and start nodes.

* a wheel in a fresh virtual environment, found through the ament index, run as
  ``ros2 run uav_planner uav_planner_node`` runs it, with nothing activated;
* ``pip install --prefix`` (the same lookup);
* a colcon workspace (``src/uav_planner`` -> ``colcon build`` -> ``. install/setup.bash``).

Each route also gets the interface package ``nav2_msgs`` (Nav2's ``ComputePathToPose``, which the
node serves as ``compute_path_to_pose``) the way docs/install.md says: the wheel's environment
builds it with ``python -m uav_planner.tools.interfaces`` (the ``[interfaces]`` extra), a
``--prefix`` install uses the one of the Python it runs with, and the colcon workspace builds it as
a package of its own (``src/nav2_msgs``); the node from each install then answers an action goal.

``ros2cli`` is not on the package index, so its lookup is emulated: ``get_package_prefix``
(the ament index marker under a prefix of ``AMENT_PREFIX_PATH``), then the executable
``<prefix>/lib/<package>/<name>``. Each test then gets a plan over real DDS (loopback, own
domain) from the node that launcher started, and stops it with SIGINT (exit code 0).
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from _launch import FAST, REPO, build_wheel, clean_env, copy_sources, launch, plan_once

pytestmark = [pytest.mark.ros, pytest.mark.install]

PKG = "uav_planner"
IFACE = REPO / "uav_planner/interfaces/nav2_msgs"
EXECUTABLES = ("uav_planner_node", "uav_planner_lifecycle_node")


def ros2_run_path(package: str, executable: str, ament_prefix_path: str) -> Path:
    """What ``ros2 run <package> <executable>`` executes, looked up as ros2cli does."""
    from ament_index_python.packages import get_package_prefix

    old = os.environ.get("AMENT_PREFIX_PATH")
    os.environ["AMENT_PREFIX_PATH"] = ament_prefix_path
    try:
        prefix = Path(get_package_prefix(package))
    finally:
        if old is None:
            del os.environ["AMENT_PREFIX_PATH"]
        else:
            os.environ["AMENT_PREFIX_PATH"] = old
    exe = prefix / "lib" / package / executable
    assert exe.is_file() and os.access(exe, os.X_OK), f"{exe} is not an executable file"
    return exe


def check_share(prefix: Path) -> None:
    """The index marker, the manifest and the params YAML under ``prefix``."""
    assert (prefix / "share/ament_index/resource_index/packages" / PKG).is_file()
    assert "<name>uav_planner</name>" in (prefix / "share" / PKG / "package.xml").read_text()
    assert "ros__parameters" in (prefix / "share" / PKG / "config/params.yaml").read_text()
    for exe in EXECUTABLES:
        assert os.access(prefix / "lib" / PKG / exe, os.X_OK), exe


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel built from a copy of the repository as a fresh clone has it."""
    return build_wheel(copy_sources(tmp_path_factory.mktemp("src") / PKG), tmp_path_factory.mktemp("dist"))


def test_wheel_holds_the_ros2_run_files(wheel: Path) -> None:
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        data = "uav_planner-0.1.0.data/data/"
        for f in ("share/ament_index/resource_index/packages/uav_planner", "share/uav_planner/package.xml",
                  "share/uav_planner/config/params.yaml", *(f"lib/uav_planner/{e}" for e in EXECUTABLES)):
            assert data + f in names, f
        info = z.getinfo(data + "lib/uav_planner/uav_planner_node")
        assert (info.external_attr >> 16) & 0o111, "launcher lost its executable bit"
        entry = z.read(next(n for n in names if n.endswith(".dist-info/entry_points.txt"))).decode()
        assert "uav_planner_node = uav_planner.__main__:main" in entry
        assert "uav_planner_lifecycle_node = uav_planner.__main__:lifecycle_main" in entry
        # the interface package's sources, which `python -m uav_planner.tools.interfaces` builds
        for f in ("CMakeLists.txt", "package.xml", "NOTICE", "action/ComputePathToPose.action"):
            assert z.read(f"uav_planner/interfaces/nav2_msgs/{f}") == (IFACE / f).read_bytes(), f
        # one launcher, installed under both names
        assert z.read(data + "lib/uav_planner/uav_planner_node") == \
            z.read(data + "lib/uav_planner/uav_planner_lifecycle_node")


@pytest.fixture(scope="module")
def fresh_venv(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A new virtual environment (this interpreter's base Python) with the wheel and its dependencies."""
    venv = tmp_path_factory.mktemp("venv") / "env"
    env = clean_env()
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, env=env)
    r = subprocess.run([str(venv / "bin/python"), "-m", "pip", "install", "--quiet", str(wheel)],
                       capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    yield venv


def kernel_cache(prefix: Path) -> dict[str, tuple[int, int]]:
    """The compiled kernels Numba keeps for the ``uavcore`` installed under ``prefix``: each
    ``*.nbi`` / ``*.nbc`` file (path relative to the package) with its modification time and size."""
    (pkg,) = prefix.glob("lib/python3*/site-packages/uavcore")
    return {str(f.relative_to(pkg)): (f.stat().st_mtime_ns, f.stat().st_size)
            for ext in ("nbi", "nbc") for f in pkg.rglob(f"__pycache__/*.{ext}")}


def test_wheel_in_a_fresh_venv_runs_as_ros2_run_does(fresh_venv: Path, tmp_path: Path) -> None:
    """Also the cold start: the first node of a fresh install compiles every kernel in its warm-up,
    before READY (nothing is cached yet), and compiles nothing on its first goal (the node's
    defaults: EA4eig, DV 10, 30 000 evaluations); a second start compiles nothing at all, it loads
    the kernels its first start wrote.

    These are facts of the kernel cache, counted in files: how long a start or the first plan takes
    depends on the machine and its load, and is measured by the latency benchmark
    (``python -m uav_planner.tools.bench_latency``) and printed here for the log."""
    check_share(fresh_venv)
    exe = ros2_run_path(PKG, "uav_planner_node", str(fresh_venv))
    assert exe == fresh_venv / "lib/uav_planner/uav_planner_node"
    env = clean_env(AMENT_PREFIX_PATH=str(fresh_venv))
    assert kernel_cache(fresh_venv) == {}, "the fresh install already holds compiled kernels"
    # nothing activated: the launcher finds the environment's Python by itself
    cold: dict[str, float] = {}
    at_ready: dict[str, tuple[int, int]] = {}
    node = launch([str(exe)], tmp_path, env=env, name="cold")
    cmd, _ = plan_once(node, waypoints=10, times=cold, at_ready=lambda: at_ready.update(kernel_cache(fresh_venv)))
    assert str(fresh_venv / "bin/uav_planner_node") in cmd, cmd
    first = (fresh_venv / "bin/uav_planner_node").read_text().splitlines()[0]
    assert first == f"#!{fresh_venv / 'bin/python'}", first
    compiled = kernel_cache(fresh_venv)
    assert at_ready, "the cold start's warm-up compiled no kernel into the install's cache"
    assert compiled == at_ready, ("the first goal compiled kernels the warm-up had not: "
                                  f"{sorted(set(compiled.items()) ^ set(at_ready.items()))}")
    warm: dict[str, float] = {}
    plan_once(launch([str(exe)], tmp_path, env=env, name="warm"), waypoints=10, times=warm)
    again = kernel_cache(fresh_venv)
    assert again == compiled, f"the second start compiled again: {sorted(set(again.items()) ^ set(compiled.items()))}"
    print(f"\nfresh wheel install: cold start ready after {cold['ready']:.1f} s ({len(compiled)} kernel cache files "
          f"written before READY), first plan {cold['first_plan']:.3f} s; second start (nothing compiled): the node "
          f"READY after {warm['node_ready']:.2f} s, seen by the client after {warm['ready']:.2f} s, first plan "
          f"{warm['first_plan']:.3f} s (load {os.getloadavg()[0]:.1f})")
    # no nav2_msgs in this environment yet: the node plans all the same and says how to get the action
    assert "the compute_path_to_pose action is off: nav2_msgs is not installed" in node.log.read_text()
    assert "python -m uav_planner.tools.interfaces" in node.log.read_text()


@pytest.mark.slow  # about 70 s: the [interfaces] wheels and a CMake build (make setup runs the same build)
def test_wheel_venv_builds_nav2_msgs_and_serves_the_action(fresh_venv: Path, wheel: Path, tmp_path: Path) -> None:
    import time

    py = str(fresh_venv / "bin/python")
    env = clean_env()
    r = subprocess.run([py, "-m", "pip", "install", "--quiet", f"{wheel}[interfaces]"], capture_output=True,
                       text=True, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    t = time.monotonic()
    r = subprocess.run([py, "-m", "uav_planner.tools.interfaces"], capture_output=True, text=True, env=env,
                       cwd=tmp_path)
    built = time.monotonic() - t
    assert r.returncode == 0 and "built and installed nav2_msgs" in r.stdout, r.stdout + r.stderr
    print(f"\nnav2_msgs built into a fresh venv in {built:.1f} s: {r.stdout.strip()}")
    # built once: a second run finds it and builds nothing
    again = subprocess.run([py, "-m", "uav_planner.tools.interfaces"], capture_output=True, text=True, env=env)
    assert again.returncode == 0 and "nothing to build" in again.stdout, again.stdout + again.stderr
    assert (fresh_venv / "share/nav2_msgs/action/ComputePathToPose.action").read_bytes() == \
        (IFACE / "action/ComputePathToPose.action").read_bytes()
    exe = ros2_run_path(PKG, "uav_planner_node", str(fresh_venv))
    node = launch([str(exe)], tmp_path, *FAST, env=clean_env(AMENT_PREFIX_PATH=str(fresh_venv)))
    plan_once(node, action=True)


def test_launcher_names_what_is_missing(fresh_venv: Path, tmp_path: Path) -> None:
    # a copy of the launcher in a prefix without the console scripts fails clearly
    lib = tmp_path / "lib/uav_planner"
    lib.mkdir(parents=True)
    exe = lib / "uav_planner_node"
    exe.write_bytes((fresh_venv / "lib/uav_planner/uav_planner_node").read_bytes())
    exe.chmod(0o755)
    r = subprocess.run([str(exe)], capture_output=True, text=True, env=clean_env())
    assert r.returncode == 127 and f"{tmp_path}/bin/uav_planner_node is missing" in r.stderr


def test_pip_install_prefix_runs_as_ros2_run_does(wheel: Path, tmp_path: Path) -> None:
    prefix = tmp_path / "prefix"
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--ignore-installed",
                        "--prefix", str(prefix), str(wheel)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    check_share(prefix)
    exe = ros2_run_path(PKG, "uav_planner_node", str(prefix))
    # --ignore-installed: without it pip removes this checkout's own (editable) installation
    # the dependencies come from this interpreter's environment, the package from the prefix:
    # the launcher puts the prefix's site-packages first on PYTHONPATH
    env = clean_env(AMENT_PREFIX_PATH=str(prefix))
    site = next(prefix.glob("lib/python3*/site-packages"))
    shown = subprocess.run([sys.executable, "-c", "import uav_planner; print(uav_planner.__file__)"],
                           capture_output=True, text=True, env=dict(env, PYTHONPATH=str(site)), cwd=tmp_path)
    assert shown.stdout.strip().startswith(str(site)), shown.stdout + shown.stderr
    # the interface package comes with the environment of the Python the prefix runs with (make setup
    # built it into this one); the tool installed in the prefix sees it
    check = subprocess.run([sys.executable, "-m", "uav_planner.tools.interfaces", "--check"], capture_output=True,
                           text=True, env=dict(env, PYTHONPATH=str(site)), cwd=tmp_path)
    assert check.returncode == 0 and "importable" in check.stdout, check.stdout + check.stderr
    node = launch([str(exe)], tmp_path, *FAST, env=env)
    cmd, environ = plan_once(node, action=True)
    assert str(prefix / "bin/uav_planner_node") in cmd, cmd
    assert environ["PYTHONPATH"].split(":")[0] == str(site), environ.get("PYTHONPATH")
    # the same prefix run with a Python that has no rclpy: what is missing, and how to install it
    bare = getattr(sys, "_base_executable", "")
    if bare and bare != sys.executable and subprocess.run([bare, "-c", "import rclpy"], capture_output=True,
                                                          env=env).returncode != 0:
        r = subprocess.run([bare, "-m", "uav_planner"], capture_output=True, text=True,
                           env=dict(env, PYTHONPATH=str(site)), cwd=tmp_path, timeout=60)
        assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
        assert "rclpy" in r.stderr and "-m pip install 'ros-jazzy-rclpy[fastrtps]" in r.stderr, r.stderr


def test_colcon_workspace_build_and_ros2_run(tmp_path: Path) -> None:
    colcon = Path(sys.executable).parent / "colcon"
    if not colcon.exists():
        pytest.skip("colcon is not installed (the [colcon] extra, part of [test])")
    ws = tmp_path / "ws"
    (ws / "src").mkdir(parents=True)
    copy_sources(ws / "src" / PKG)
    import shutil

    shutil.copytree(ws / "src" / PKG / "uav_planner/interfaces/nav2_msgs", ws / "src/nav2_msgs")  # docs/install.md
    env = dict(os.environ)
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    # the ament_cmake package is built with the ROS wheels' CMake packages (found through CMake and the
    # ament index) and this Python
    venv = Path(sys.prefix)
    env.update(PATH=f"{venv / 'bin'}:{env['PATH']}", CMAKE_PREFIX_PATH=str(venv), AMENT_PREFIX_PATH=str(venv))
    fix = subprocess.run([sys.executable, "-m", "uav_planner.tools.interfaces", "--repair-cmake"], cwd=ws / "src" / PKG,
                         capture_output=True, text=True, env=env)
    assert fix.returncode == 0 and "repaired" in fix.stdout, fix.stdout + fix.stderr
    r = subprocess.run([str(colcon), "build", "--event-handlers", "console_direct-", "--cmake-args",
                        f"-DPython3_EXECUTABLE={sys.executable}", "-DBUILD_TESTING=OFF", "-G", "Ninja"],
                       cwd=ws, capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    install = ws / "install"
    check_share(install / PKG)
    assert (install / "nav2_msgs/share/nav2_msgs/action/ComputePathToPose.action").is_file()
    # what a user's shell has after `. install/setup.bash`
    dump = subprocess.run(["bash", "-c", f". {install}/setup.bash && env -0"], capture_output=True, env=clean_env())
    assert dump.returncode == 0, dump.stderr
    sourced = dict(kv.split("=", 1) for kv in dump.stdout.decode().split("\0") if "=" in kv)
    assert str(install / PKG) in sourced["AMENT_PREFIX_PATH"].split(":")
    exe = ros2_run_path(PKG, "uav_planner_node", sourced["AMENT_PREFIX_PATH"])
    assert exe == install / PKG / "lib/uav_planner/uav_planner_node"
    node = launch([str(exe)], tmp_path, *FAST, env=sourced)
    cmd, _ = plan_once(node, action=True)
    assert str(install / PKG / "bin/uav_planner_node") in cmd, cmd
    # the node's nav2_msgs is the workspace's
    got = subprocess.run([sys.executable, "-c", "import nav2_msgs; print(nav2_msgs.__file__)"], capture_output=True,
                         text=True, env=sourced, cwd=tmp_path)
    assert got.stdout.strip().startswith(str(install / "nav2_msgs")), got.stdout + got.stderr
    # the node ran the workspace's copy of the package, not this checkout
    site = next((install / PKG).glob("lib/python3*/site-packages"))
    shown = subprocess.run([sys.executable, "-c", "import uav_planner; print(uav_planner.__file__)"],
                           capture_output=True, text=True, env=sourced, cwd=tmp_path)
    assert shown.stdout.strip().startswith(str(site)), shown.stdout + shown.stderr
