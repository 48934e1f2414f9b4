# Sample parameters for the uav_planner node.
#   python -m uav_planner --ros-args --params-file uav_planner/config/params.yaml
# "/**:" applies to the node under any name and namespace (a plain "uav_planner:" key does
# not apply once the node is namespaced, e.g. -r __ns:=/uav1).
/**:
  ros__parameters:
    optimizer: "EA4eig"         # any uavcore registry name (uavcore.OPTIMIZERS)
    waypoints: 10               # DV: free waypoints; the path has waypoints + 2 poses
    budget_base: 1000           # B: evaluations = 3 * waypoints * B ...
    budget_evaluations: 0       # ... unless this is > 0
    seed: 1                     # -1 = fresh entropy per request
    time_limit: 0.0             # seconds per request, 0 = none (best-so-far path is returned)
    altitude_min: 100.0         # altitude band above the terrain (m)
    altitude_max: 200.0
    default_altitude: 150.0     # used for start/goal poses with z = 0 (RViz "2D Goal Pose")
    instance: "uav56-v1/00"     # start-up scene: suite id or instance .npz (read-only)
    heightmap_resolution: 1.0   # m/cell of heightmaps received on ~heightmap
    heightmap_origin_x: 0.0     # map position of the outer corner of cell (row 0, col 0)
    heightmap_origin_y: 0.0
    max_map_cells: 4000000      # larger heightmaps are rejected
    progress_rate: 5.0          # Hz of best-so-far paths on ~/progress, 0 = off
    progress_log_interval: 3.0  # s between log lines of a plan in progress, 0 = off
    terrain_clearance: false    # extended cost model switches
    finite_height_threats: false
    free_heading: true          # any heading per step (false: the study's +-45 deg cone)
    seed_route: true            # warm start from threat-free routes (terrain-aware and shortest)
    collision_penalty: 1000000.0  # J_pen per collision (the study's: 1e4)
    parallel_kernel: false      # true: large batches on all Numba threads
    warm_start: false           # true: same start, goal and DV re-planned from the previous best path
    record: false               # MCAP run records (uavcore.records) ...
    record_dir: "out/node_bag"     # ... in this rosbag2 bag folder
    warmup: true                # the start-up warm-up plan (read-only)
