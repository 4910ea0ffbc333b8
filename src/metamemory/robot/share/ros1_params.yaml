# ROS 1 private parameters of the metamemory node: rosparam load ros1_params.yaml /metamemory
# (before `metamemory ros1 --memory mem --vlm ...`). The same names as params.yaml (ROS 2).
recording: "robot-{date}"
pose_source: "pose_with_covariance"  # odometry | pose | pose_with_covariance | tf
pose_topic: "/amcl_pose"
map_frame: "map"
base_frame: "base_link"
frame_rate: 4.0
quiet: 5.0
max_position_std: 1.0
goal_at: "seen_from"
image_topic: "/camera/rgb/image_raw"
goal_topic: "/move_base_simple/goal"
question_topic: "/metamemory/question"
