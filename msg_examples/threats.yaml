# visualization_msgs/msg/MarkerArray on threats: DELETEALL replaces the instance's threats,
# then two CYLINDER threats. pose.position is the cylinder's centre (base + height / 2),
# scale.x = scale.y = diameter, scale.z = height (metres, frame map).
markers:
  - header: {frame_id: map}
    action: 3            # DELETEALL
  - header: {frame_id: map}
    ns: threats
    id: 0
    type: 3              # CYLINDER
    action: 0            # ADD
    pose: {position: {x: 420.0, y: 470.0, z: 150.0}, orientation: {w: 1.0}}
    scale: {x: 160.0, y: 160.0, z: 300.0}
    color: {r: 0.9, g: 0.15, b: 0.1, a: 0.5}
  - header: {frame_id: map}
    ns: threats
    id: 1
    type: 3
    action: 0
    pose: {position: {x: 600.0, y: 300.0, z: 150.0}, orientation: {w: 1.0}}
    scale: {x: 120.0, y: 120.0, z: 300.0}
    color: {r: 0.9, g: 0.15, b: 0.1, a: 0.5}
