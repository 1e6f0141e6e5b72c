# How a bag's topics become control ticks (docs/logs.md, "ROS bags").
topics:
  odom: /odom          # nav_msgs/msg/Odometry (required): pose and twist
  scan: /scan          # sensor_msgs/msg/LaserScan (required): reduced to the beams below
  cmd: null            # geometry_msgs/msg/Twist (optional): v_cmd, omega_cmd
  path: null           # nav_msgs/msg/Path (optional): the reference path
  goal: null           # geometry_msgs/msg/PoseStamped (optional): the episode's goal
  contact: null        # std_msgs/msg/Bool (optional): in physical contact
  clearance: null      # std_msgs/msg/Float32 | Float64 | sensor_msgs/msg/Range (optional)
  episode: null        # any message with a `data` field: a new value starts an episode
dt: 0.1                # control tick (s)
max_range: 5.0         # m: longer returns and no echo read as this
beam_angles_deg: [-90.0, -45.0, 0.0, 45.0, 90.0]   # 0 = straight ahead, positive left
beam_half_width_deg: 22.5   # each beam: the minimum over angle +- this of the scan
split_gap_s: 1.0       # an odometry or scan gap longer than this ends the episode
min_ticks: 2           # shorter pieces are dropped
max_stamp_backstep_s: 0.1   # a topic's header stamps may fall back by this much (s) in
                            # recording order (reordering, sorted); more is refused
