# geometry_msgs/msg/PoseWithCovarianceStamped on initialpose (what RViz "2D Pose Estimate"
# sends): the new start. z = 0 means "default_altitude above the terrain".
header:
  frame_id: map
pose:
  pose:
    position: {x: 120.0, y: 140.0, z: 0.0}
    orientation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}
