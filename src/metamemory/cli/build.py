"""``metamemory build``: cut a recording into segments, caption, embed and store them (resumable).

A build that stored fewer segments than it cut ends with one error line (how many failed, the
first error) and status 2 (idle segments consolidated away are done, not missing);
``--rebuild`` is the explicit way to re-cut a memory with other settings.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..errors import MetamemoryError
from .common import EPILOG, add_backend_flags, backend_settings, log


def add_build(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "build",
        help="build (or resume) a memory from a recording",
        description="Cut a recording into segments, caption each with a VLM, embed the captions and store "
        "caption, embedding, 2x2 tiled image and mean pose per segment. Re-running the same command "
        "resumes: stored segments are skipped, failed ones retried, and a recording that grew since "
        "(more frames or captions appended) gets only its new segments.",
        epilog="recording formats (detected from the path, or --format):\n"
        "  folder    DIR/camera/<unix-ts>.png + DIR/odometry.txt (timestamp x y z [qx qy qz qw])\n"
        "  tum       DIR/rgb.txt + DIR/groundtruth.txt (TUM RGB-D)\n"
        "  video     FILE.mp4 + poses CSV (--poses; default FILE.csv or poses.csv beside it)\n"
        "  rosbag    ROS 1 .bag or ROS 2 bag folder (image + odometry/pose topics)\n"
        "  captions  JSON list of {caption, time, position, start_time?, end_time?}\n\n" + EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("recording", help="path of the recording (folder, video, bag or captions JSON)")
    p.add_argument("--memory", required=True, help="memory directory to create or extend")
    p.add_argument("--format", help="recording format if detection is not wanted")
    p.add_argument("--vlm", help="captioning VLM, e.g. openai:gpt-4o, vllm:Qwen/Qwen2.5-VL-7B-Instruct, sim")
    p.add_argument(
        "--segment-seconds",
        type=positive_seconds,
        help="segment length in seconds (default: the memory's own; 3 for a new memory)",
    )
    p.add_argument(
        "--rebuild",
        action="store_true",
        help="delete every stored segment, tile and cache of the memory first, then build "
        "(to re-cut it with other --segment-seconds, or after its store was lost)",
    )
    p.add_argument(
        "--consolidate",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="keep only the first and last segment of a robot standing still, uncaptioned between "
        "(default: the memory's own choice; on for a new memory). --no-consolidate stores every segment",
    )
    p.add_argument("--concurrency", type=int, help="model requests in flight at once (default 4)")
    p.add_argument(
        "--store-uri", help="Milvus server URI (http://host:19530); default: a Milvus Lite file in MEMDIR"
    )
    p.add_argument("--poses", help="video: CSV of timestamped poses")
    p.add_argument(
        "--start-time", type=float, help="video: unix time of the first frame (default: first pose)"
    )
    p.add_argument("--image-topic", help="rosbag: image topic (raw or compressed)")
    p.add_argument("--pose-topic", help="rosbag: odometry / pose topic")
    p.add_argument("--depth-topic", help="rosbag: depth image topic (16UC1 mm or 32FC1 m)")
    p.add_argument("--camera-info-topic", help="rosbag: sensor_msgs/CameraInfo topic of the camera")
    p.add_argument(
        "--no-depth",
        action="store_true",
        help="do not keep depth maps beside the tiles (answers then localise things from bearings only)",
    )
    p.add_argument("--clip-to-poses", action="store_true", help="drop frames outside the pose time range")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_backend_flags(p)
    p.set_defaults(func=cmd_build)


def positive_seconds(text: str) -> float:
    """argparse type of --segment-seconds: a finite number above zero."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds (e.g. 3), got {text!r}")
    return value


def cmd_build(args: argparse.Namespace) -> int:
    from ..backends.registry import resolve
    from ..building.pipeline import BuildIncompleteError, build_memory
    from ..building.resume import adopt_grown_recording, check_captions_settings
    from ..memory import META_FILE, Memory
    from ..models import default_vlm_spec
    from ..recordings import open_recording

    settings = backend_settings(args, vlm=args.vlm, concurrency=args.concurrency)
    options = {
        k: v
        for k, v in {
            "poses": args.poses,
            "start_time": args.start_time,
            "image_topic": args.image_topic,
            "pose_topic": args.pose_topic,
            "depth_topic": args.depth_topic,
            "camera_info_topic": args.camera_info_topic,
        }.items()
        if v is not None
    }
    recording = open_recording(
        args.recording, format=args.format, clip_to_poses=args.clip_to_poses, **options
    )
    check_captions_settings(recording, args.segment_seconds, args.consolidate)  # before memory.json
    backend_options = settings.backend_options()
    memdir = Path(args.memory)
    embedder_spec = settings.embedder
    if args.embedder is None and (memdir / META_FILE).exists():
        embedder_spec = Memory.open(memdir).embedder_name  # extend with the embedder it was built with
    embedder = resolve("embedder", embedder_spec, **backend_options)
    memory = Memory.create(
        memdir, embedder.name, embedder.dimension, store_uri=args.store_uri, embedder=embedder
    )
    adopt_grown_recording(recording, memory)  # before the VLM learns the recording's id
    caption_only = recording.format == "captions"
    vlm = None
    if not caption_only:
        spec = default_vlm_spec({recording.id: recording.path}, settings.vlm)  # sim for a simulated one
        if not spec:
            raise MetamemoryError(
                "no VLM configured to caption the frames: pass --vlm (openai:gpt-4o with OPENAI_API_KEY, "
                "ollama:qwen2.5vl:7b, vllm:MODEL --base-url URL) or --vlm sim for simulated recordings"
            )
        vlm = resolve("vlm", spec, recordings={recording.id: recording.path}, **backend_options)
    log.info("building %s (%s, id %s) into %s", recording.path, recording.format, recording.id, memdir)
    with memory:
        stats = build_memory(
            recording,
            memory,
            vlm,
            embedder,
            seconds=args.segment_seconds,
            concurrency=settings.concurrency,
            progress=not args.no_progress,
            rebuild=args.rebuild,
            depth=not args.no_depth,
            consolidate=args.consolidate,
        )
        total = memory.store.count()
    state = "interrupted" if stats.interrupted else "done" if stats.complete else "incomplete"
    print(
        f"{state}: {stats.added} segments added, {stats.already_stored} already stored, "
        f"{stats.consolidated} idle consolidated, {stats.unreadable_frames} unreadable frames, {total} memories in {memdir} ({stats.seconds:.1f} s)"
    )
    if stats.rejected_segments:
        print(
            f"rejected: {stats.rejected_segments} segments left out, their values cannot be stored "
            f"(first: {stats.first_rejection})"
        )
    if duplicates := getattr(recording, "duplicates", 0):
        print(f"duplicates: {duplicates} entries repeated in {recording.path.name} are stored once")
    if stats.captions_cut:
        print(f"cut: {stats.captions_cut} captions longer than the limit were cut")
    if stats.depth_segments:
        print(f"depth: kept for {stats.depth_segments} of the added segments (things are localised from it)")
    if stats.interrupted:
        return 130
    if not stats.complete:
        raise BuildIncompleteError(stats.failure_message(str(recording.path)))
    return 0
