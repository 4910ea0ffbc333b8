"""ROS 2 launch file for the metamemory node (NOT RUN HERE: rclpy cannot be installed on the
machines this project is tested on).

    ros2 launch $(python -c "import metamemory.robot, os; print(os.path.dirname(metamemory.robot.__file__))")/share/metamemory.launch.py \
        memory:=/data/mem vlm:=openai:gpt-4o

``metamemory`` is a pip package, not an ament package, so the node is started as a process
(``metamemory ros2``) with this folder's params.yaml; ``params`` overrides it.
"""

from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration

HERE = Path(__file__).resolve().parent


def generate_launch_description():
    memory, vlm, params = (
        LaunchConfiguration("memory"),
        LaunchConfiguration("vlm"),
        LaunchConfiguration("params"),
    )
    return LaunchDescription(
        [
            DeclareLaunchArgument("memory", description="memory directory (created when new)"),
            DeclareLaunchArgument("vlm", default_value="openai:gpt-4o", description="captioning VLM"),
            DeclareLaunchArgument("params", default_value=str(HERE / "params.yaml")),
            ExecuteProcess(
                cmd=[
                    "metamemory",
                    "ros2",
                    "--memory",
                    memory,
                    "--vlm",
                    vlm,
                    "--ros-args",
                    "--params-file",
                    params,
                ],
                output="screen",
                sigterm_timeout="120",  # the node stores the segment in progress before it exits
            ),
        ]
    )
