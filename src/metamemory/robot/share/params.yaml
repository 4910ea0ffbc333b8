# ROS 2 parameters of the metamemory node (metamemory ros2 ... --ros-args --params-file params.yaml).
# Every name is also a flag of `metamemory ros1` / `metamemory ros2` (--frame-rate ...); a flag wins.
# ROS 1: the same names as private parameters, see ros1_params.yaml.
metamemory:
  ros__parameters:
    recording: "robot-{date}"        # one recording a day: later days can supersede earlier sightings
    pose_source: "odometry"          # odometry | pose | pose_with_covariance | tf
    map_frame: "map"
    base_frame: "base_link"          # with pose_source tf: the pose of base_frame in map_frame
    frame_rate: 4.0                  # frames kept per second (a segment's tile shows four)
    quiet: 5.0                       # seconds without frames that complete the segment in progress
    max_position_std: 1.0            # metres; frames are not stored above it (0: no check)
    max_yaw_std: 0.0                 # degrees; 0: no check
    max_pose_gap: 1.0                # seconds between two poses a frame may be interpolated across
    goal_at: "seen_from"             # seen_from (where the robot stood, facing the thing) | answer
    image_topic: "/camera/image_raw"
    compressed_image_topic: ""       # e.g. /camera/image_raw/compressed
    depth_topic: ""                  # 16UC1 or 32FC1, with camera_info_topic
    camera_info_topic: ""
    pose_topic: "/odom"              # e.g. /amcl_pose with pose_source pose_with_covariance
    question_topic: "/metamemory/question"
    goal_topic: "/goal_pose"         # Nav2's bt_navigator
    path_topic: "/metamemory/path"
    markers_topic: "/metamemory/markers"
    answer_topic: "/metamemory/answer"
    status_topic: "/metamemory/status"
