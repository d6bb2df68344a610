# A work cell for `rfgrasp run TREE --world ur --config docs/cells/example.yaml` (docs/hardware.md).
# World frame: the centre of the table top, x away from the robot, y to its left, z up, metres.
name: lab-cell
control_period: 0.05            # s: the tree ticks at 20 Hz

robot:
  host: 192.168.1.10            # the UR controller (RTDE 30004, dashboard 29999)
  base_pose:                    # robot base (DH frame 0) in the world frame; the planner assumes this one
    position: [-0.10, 0.0, 0.16]
    rpy_deg: [0, 0, 180]
  tcp: [0, 0, 0.150, 0, 0, 0]   # flange to the fingertip centre, set on the controller (UR pose vector)
  joint_speed: 0.5              # rad/s, leading axis (moveJ)
  joint_acceleration: 1.0       # rad/s^2
  tool_speed: 0.15              # m/s (moveL)
  tool_acceleration: 0.5        # m/s^2
  gripper:
    type: robotiq_socket        # or tool_io (digital_out: 0)
    port: 63352

camera:
  serial: "036522070000"        # RealSense D415
  width: 640
  height: 480
  fps: 30
  hand_eye:                     # flange to the camera's optical frame: `rfgrasp hand-eye SAMPLES.yaml`
    position: [0.0, 0.075, 0.045]
    rpy_deg: [0, 0, 0]

rfid:
  host: 192.168.1.20            # LLRP reader (Impinj R420 or any reader reporting RF phase)
  port: 5084
  channel_mhz: {first: 902.75, step: 0.5}   # the reader's hop table (FCC)
  read_window: 0.5              # s per localisation round
  min_rssi_dbm: -85
  phase_noise: 0.1              # rad per read
  range_floor: 0.01             # m per antenna, added in quadrature
  antennas:                     # measured positions; range_offset: cable and reader delay (calibrated)
    - {id: 1, position: [-0.45, -0.70, 0.0], range_offset: 2.41}
    - {id: 2, position: [-0.45, 0.70, 0.0], range_offset: 2.43}
    - {id: 3, position: [0.50, -0.70, -0.25], range_offset: 3.02}
    - {id: 4, position: [0.50, 0.70, -0.25], range_offset: 3.05}
    - {id: 5, position: [0.55, 0.0, -0.05], range_offset: 2.70}
    - {id: 6, position: [-0.50, 0.0, -0.30], range_offset: 3.11}
  tags:                         # the names trees use -> EPC-96 and product attributes
    E200-0000-0001: {epc: e20000000000000000000001, category: tool}

workspace:                      # every tool target must lie inside this box (m, world frame)
  low: [-0.45, -0.65, 0.0]
  high: [0.45, 0.65, 0.75]

places:
  set_aside: {center: [-0.30, 0.45, 0.0], half_extents: [0.08, 0.10, 0.02]}
