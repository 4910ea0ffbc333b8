"""``metamemory ros1`` / ``metamemory ros2``: the memory as a ROS node (:mod:`metamemory.robot`).

The flags are the bridge's parameters (:class:`~metamemory.robot.settings.BridgeSettings`), each
also readable as a ROS parameter of the node by the same name with underscores (``~frame_rate``
in ROS 1; a declared parameter in ROS 2, e.g. from the package's ``params.yaml``); a flag given
wins over the parameter. Only the standard library is imported until the command runs.
"""

from __future__ import annotations

import argparse
import dataclasses

from .common import add_backend_flags, backend_settings

EXAMPLES = """\
examples:
  metamemory ros1 --memory mem --vlm openai:gpt-4o --image-topic /camera/rgb/image_raw --pose-topic /odom
  metamemory ros1 --memory mem --vlm ollama:qwen2.5vl:7b --pose-source pose_with_covariance --pose-topic /amcl_pose
  metamemory ros2 --memory mem --vlm openai:gpt-4o --pose-source tf      # map -> base_link from /tf
  metamemory ros1 --server http://10.0.0.5:8765 --token-file token         # a served memory stores and answers
  rostopic pub -1 /metamemory/question std_msgs/String "data: 'Where is the fire extinguisher?'"
"""


def _bridge_flags(p: argparse.ArgumentParser) -> None:
    from ..robot.settings import GOAL_AT, POSE_SOURCES, BridgeSettings, Topics

    g = p.add_argument_group("bridge (also ROS parameters of the node, by the same names)")
    for f in dataclasses.fields(BridgeSettings):
        if f.name == "topics":
            continue
        kind = type(f.default)
        choices = POSE_SOURCES if f.name == "pose_source" else GOAL_AT if f.name == "goal_at" else None
        g.add_argument(
            f"--{f.name.replace('_', '-')}", dest=f.name, type=kind, choices=choices, default=None,
            help=f"default {f.default!r}",
        )  # fmt: skip
    t = p.add_argument_group("topics")
    for f in dataclasses.fields(Topics):
        default = (
            "/move_base_simple/goal (ROS 1), /goal_pose (ROS 2)" if f.name == "goal" else repr(f.default)
        )
        t.add_argument(f"--{f.name.replace('_', '-')}-topic", dest=f"{f.name}_topic", default=None,
                       help=f"default {default}")  # fmt: skip


def _add(sub: argparse._SubParsersAction, middleware: str) -> None:
    version = {"ros1": "ROS 1 (rospy; tested against a real master)", "ros2": "ROS 2 (rclpy; not run here)"}
    p = sub.add_parser(
        middleware,
        help=f"run the memory as a {version[middleware].split(' (')[0]} node: remember while driving, "
        "answer questions with a navigation goal",
        description=f"A {version[middleware]} node: stores camera frames and poses as they arrive "
        "(the build's segments, ids and consolidation; a restart resumes) and answers questions from "
        "a std_msgs/String topic with a geometry_msgs/PoseStamped goal, a nav_msgs/Path, markers "
        "and the answer's JSON.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--memory", help="memory directory (created when new); or --server")
    p.add_argument(
        "--server", metavar="URL",
        help="store into (and ask) a running `metamemory serve --vlm ...` instead, e.g. http://127.0.0.1:8765: "
        "the node cuts the segments, the server captions and stores them",
    )  # fmt: skip
    p.add_argument(
        "--token-file", metavar="FILE",
        help="with --server: file holding the server's bearer token (default: $METAMEMORY_TOKEN)",
    )  # fmt: skip
    p.add_argument("--vlm", help="VLM that captions the camera's segments, e.g. openai:gpt-4o (required with --memory)")
    p.add_argument("--llm", help="agent LLM (default: none -> the offline rule planner)")
    p.add_argument("--node-name", default="metamemory", help="the node's name (default metamemory)")
    p.add_argument(
        "--sim-recording", metavar="DIR",
        help="with --vlm sim: the simulated campus recording being played (its bag, see `metamemory bag`); "
        "the simulated VLM reads what the camera saw from it",
    )  # fmt: skip
    if middleware == "ros2":
        p.add_argument("--ros-args", nargs=argparse.REMAINDER, default=None, dest="ros_args",
                       help="the rest goes to rclpy: -p name:=value, --params-file FILE, -r from:=to")  # fmt: skip
    add_backend_flags(p)
    _bridge_flags(p)
    p.set_defaults(func=cmd_robot, middleware=middleware)


def add_ros1(sub: argparse._SubParsersAction) -> None:
    _add(sub, "ros1")
    p = sub.add_parser(
        "bag",
        help="write a recording as a ROS 1 bag (compressed images + odometry), to try the node with no robot",
        description="Write RECORDING (any format build reads: the simulated campus, a frame folder, a "
        "video with poses) as a ROS 1 bag: each frame a sensor_msgs/CompressedImage on "
        "/camera/image_raw/compressed, its pose a nav_msgs/Odometry on /odom, stamped with its time.",
    )
    p.add_argument("recording", help="the recording (as for build)")
    p.add_argument("out", help="the .bag file to write")
    p.add_argument(
        "--no-depth", action="store_true", help="leave the recording's depth maps and intrinsics out"
    )
    p.set_defaults(func=cmd_bag)


def add_ros2(sub: argparse._SubParsersAction) -> None:
    _add(sub, "ros2")


def cmd_bag(args: argparse.Namespace) -> int:
    from ..recordings import open_recording
    from ..robot.bag import CAMERA_INFO_TOPIC, DEPTH_TOPIC, IMAGE_TOPIC, POSE_TOPIC, write_bag

    n, with_depth = write_bag(open_recording(args.recording), args.out, depth=not args.no_depth)
    print(f"{args.out}: {n} frames on {IMAGE_TOPIC}, poses on {POSE_TOPIC}")
    if with_depth:
        print(f"{with_depth} depth maps on {DEPTH_TOPIC}, intrinsics on {CAMERA_INFO_TOPIC}")
    return 0


def _check_target(args: argparse.Namespace) -> str | None:
    """The server's token with --server (None without); a clear error for a wrong combination."""
    from ..errors import MetamemoryError

    if (args.memory is None) == (args.server is None):
        raise MetamemoryError(
            f"{args.middleware} needs --memory DIR (a memory on this machine) or --server URL (a running "
            "`metamemory serve --vlm ...`), one of the two"
        )
    if args.server is None:
        if args.token_file is not None:
            raise MetamemoryError("--token-file is for --server; a local --memory needs no token")
        return None
    local = [f for f, v in (("--vlm", args.vlm), ("--llm", args.llm), ("--sim-recording", args.sim_recording)) if v]
    if local:
        raise MetamemoryError(
            f"{', '.join(local)} cannot be used with --server: the server captions and answers with the "
            "models it was started with (`metamemory serve --memory DIR --vlm ...`); drop them"
        )
    from ..serve.client import RemoteMemory
    from ..serve.security import client_token

    RemoteMemory(args.server)  # a malformed URL is refused before the node starts
    return client_token(args.token_file)


def cmd_robot(args: argparse.Namespace) -> int:
    from ..robot.node import merged_settings, open_bridge, open_served_bridge
    from ..robot.settings import BridgeSettings

    token = _check_target(args)
    models = backend_settings(args, vlm=args.vlm, llm=args.llm)
    names = list(BridgeSettings().names())
    flags = {n: getattr(args, n) for n in names}

    def factory(read_params):  # the node's parameters are known once it is up
        settings = merged_settings(flags, read_params(names), args.middleware)
        if args.server is not None:
            return open_served_bridge(args.server, token, settings)
        return open_bridge(
            args.memory,
            settings,
            models,
            embedder_named=args.embedder is not None,
            sim_recording=args.sim_recording,
        )

    if args.middleware == "ros1":
        from ..robot.ros1 import run

        return run(factory, args.node_name)
    from ..robot.ros2 import run as run2

    return run2(factory, args.node_name, args.ros_args)
