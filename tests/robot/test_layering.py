"""The robot package sits above the Memory façade: the core never imports it, it imports no ROS
package until a node starts, and ``metamemory ros1 --help`` stays light."""

from __future__ import annotations

import json
import subprocess
import sys

PROBE = """
import json, sys
{code}
print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] in {{"rospy", "rclpy", "rerun", "numpy"}}
                        or m.startswith("metamemory.robot"))))
"""


def _loaded(code: str) -> list[str]:
    done = subprocess.run(
        [sys.executable, "-c", PROBE.format(code=code)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_core_never_imports_the_robot_package():
    core = "import metamemory.agent.ask, metamemory.building.pipeline, metamemory.serve.service, metamemory.memory"
    assert not [m for m in _loaded(core) if m.startswith("metamemory.robot")]


def test_the_adapters_import_no_ros_package_until_a_node_starts():
    loaded = _loaded("import metamemory.robot.ros1, metamemory.robot.ros2, metamemory.robot.rerun_view")
    assert not {"rospy", "rclpy", "rerun"} & {m.split(".")[0] for m in loaded}


def test_ros1_help_stays_light():
    code = "from metamemory.cli import main\ntry:\n    main(['ros1', '--help'])\nexcept SystemExit:\n    pass"
    assert "numpy" not in _loaded(code)


def test_without_rospy_the_node_says_how_to_get_it(tmp_path):
    import importlib.util
    import os

    import pytest

    if importlib.util.find_spec("rospy") is not None:
        pytest.skip("rospy is importable here without the Debian path")
    env = {**os.environ, "METAMEMORY_ROS_PYTHONPATH": str(tmp_path / "nothing")}
    argv = [sys.executable, "-m", "metamemory", "ros1", "--memory", str(tmp_path / "m"), "--vlm", "fake"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 2 and "needs rospy: apt-get install python3-rospy" in done.stderr
    assert not (tmp_path / "m").exists()  # nothing was created


def test_the_served_bridge_uses_only_the_servers_client():
    code = (
        "import json, sys\nimport metamemory.robot.served, metamemory.robot.node\n"
        "print(json.dumps(sorted(m for m in sys.modules if m.startswith('metamemory.serve'))))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert set(json.loads(done.stdout.strip().splitlines()[-1])) <= {
        "metamemory.serve", "metamemory.serve.client", "metamemory.serve.security"
    }
