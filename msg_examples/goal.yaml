# geometry_msgs/msg/PoseStamped on goal_pose, for the default instance uav56-v1/00 (1 m/cell,
# origin 0): the instance's goal corner. z = 0 means "default_altitude above the terrain".
header:
  frame_id: map
pose:
  position: {x: 800.0, y: 800.0, z: 0.0}
  orientation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}
