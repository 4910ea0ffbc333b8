"""The ROS 1 node (rospy): subscribe, convert, hand to the bridge; publish what it answers.

Thin on purpose: every decision is the bridge's (:mod:`.bridge`), every message conversion and the
topic table are shared with ROS 2 (:mod:`.convert`, :mod:`.wiring`). rospy is imported here only, when
the node starts.

Debian's ROS packages (``apt-get install python3-rospy ...``) install into the system Python's
``/usr/lib/python3/dist-packages``, which a virtual environment does not see; when rospy cannot
be imported that folder (or ``$METAMEMORY_ROS_PYTHONPATH``) is *appended* to ``sys.path``, after
the environment's own packages, so its numpy and Pillow stay the ones in use. A ROS install that
is sourced (``/opt/ros/noetic/setup.bash``) is found without it.
"""

from __future__ import annotations

import logging
import os
import sys
from typing import Any

from ..errors import MetamemoryError
from . import wiring
from .actions import Actions
from .bridge import Bridge
from .node import spin

log = logging.getLogger("metamemory.robot")

DEBIAN_ROS_PATH = "/usr/lib/python3/dist-packages"


def import_rospy() -> Any:
    """rospy, from the environment or from Debian's/ROS's packages appended to the path."""
    try:
        import rospy
    except ImportError:
        extra = os.environ.get("METAMEMORY_ROS_PYTHONPATH", DEBIAN_ROS_PATH)
        for folder in extra.split(os.pathsep):
            if folder and os.path.isdir(folder) and folder not in sys.path:
                sys.path.append(folder)
        try:
            import rospy
        except ImportError as exc:
            raise MetamemoryError(
                "the ROS 1 node needs rospy: apt-get install python3-rospy python3-sensor-msgs "
                "python3-nav-msgs python3-geometry-msgs (Debian), or source /opt/ros/noetic/setup.bash; "
                f"set METAMEMORY_ROS_PYTHONPATH to where it is installed otherwise ({exc})"
            ) from None
    return rospy


def params(rospy: Any, names: list[str]) -> dict[str, Any]:
    """The node's private parameters (``~name``) among ``names`` that are set."""
    return {n: rospy.get_param(f"~{n}") for n in names if rospy.has_param(f"~{n}")}


class Ros1Node:
    """Publishers and subscribers of one bridge (after ``rospy.init_node``)."""

    #: rospy queue sizes by subscription kind (:data:`.wiring.KINDS`); callbacks are quick
    QUEUE = {"sensor": 100, "pose": 200, "tf": 200, "tf_static": 100, "question": 10}

    def __init__(self, rospy: Any, bridge: Bridge) -> None:
        self.rospy, self.bridge = rospy, bridge
        topics = bridge.settings.topics
        self.msgs = m = wiring.message_classes(bridge.settings.pose_source == "tf")
        self.pubs = {
            name: rospy.Publisher(getattr(topics, name), getattr(m, cls), queue_size=10, latch=latched)
            for name, cls, latched in wiring.PUBLICATIONS
            if getattr(m, cls) is not None
        }
        for sub in wiring.subscriptions(bridge, m):  # rospy's buffer must hold a whole image message
            rospy.Subscriber(
                sub.topic, sub.cls, sub.callback, queue_size=self.QUEUE[sub.kind], buff_size=2**24
            )
        bridge.publish = self.publish
        self.watch = MasterWatch(rospy)

    def publish(self, actions: Actions) -> None:
        stamp = self.rospy.Time.now()
        for name, msg in wiring.outgoing(actions, self.msgs, self.bridge.settings.map_frame, stamp):
            self.pubs[name].publish(msg)

    def publish_status(self, text: str) -> None:
        self.watch.check()
        self.pubs["status"].publish(self.msgs.String(data=text))


class MasterWatch:
    """rospy registers a node's topics with the master once, at start: a roscore that restarts
    forgets them, and the node would hear and say nothing more. This notices a new master (its
    pid changed) and registers every publication and subscription again, through the master's
    and the node's own XML-RPC APIs, as rospy did at start."""

    def __init__(self, rospy: Any) -> None:
        import rosgraph

        self.rospy = rospy
        self.master = rosgraph.Master(rospy.get_name())
        self.pid = self._pid()
        self.restarts = 0

    def _pid(self) -> int | None:
        try:
            return int(self.master.getPid())
        except Exception:  # unreachable (restarting): socket errors, XML-RPC faults
            return None

    def check(self) -> bool:
        """Register again if the master restarted since the last check; True when it did."""
        pid = self._pid()
        if pid is None or pid == self.pid:
            return False
        import xmlrpc.client

        from rospy.impl.registration import get_topic_manager

        uri, topics = self.rospy.get_node_uri(), get_topic_manager()
        try:
            for topic, kind in topics.get_publications():
                self.master.registerPublisher(topic, kind, uri)
            node = xmlrpc.client.ServerProxy(uri)
            for topic, kind in topics.get_subscriptions():
                node.publisherUpdate("/master", topic, self.master.registerSubscriber(topic, kind, uri))
        except Exception as exc:  # the new master went away again: the next check retries
            log.warning("the ROS master restarted; registering again failed (%s), retrying", exc)
            return False
        self.pid = pid
        self.restarts += 1
        log.warning("the ROS master restarted: topics registered again (%d time(s))", self.restarts)
        return True


def _log_to_stderr() -> None:
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("metamemory: %(message)s"))
    logging.getLogger("metamemory").addHandler(handler)


def run(bridge_factory: Any, name: str = "metamemory") -> int:
    """Start the node (``bridge_factory(params)`` opens the bridge from the node's parameters),
    spin until stopped, close cleanly."""
    rospy = import_rospy()
    rospy.init_node(name, disable_signals=True)  # spin() handles SIGINT / SIGTERM: a clean close
    _log_to_stderr()  # rospy sent the root logger to its log file only
    bridge = bridge_factory(lambda names: params(rospy, names))
    node = Ros1Node(rospy, bridge)
    t = bridge.settings.topics
    cameras = ", ".join(x for x in (t.image, t.compressed_image) if x) or "no camera topic"
    log.info(
        "%s: camera %s, poses %s (%s), questions on %s",
        name,
        cameras,
        t.pose,
        bridge.settings.pose_source,
        t.question,
    )
    try:
        return spin(bridge, lambda: not rospy.is_shutdown(), node.publish_status)
    finally:
        rospy.signal_shutdown("metamemory stopped")


__all__ = ["DEBIAN_ROS_PATH", "Ros1Node", "import_rospy", "run"]
