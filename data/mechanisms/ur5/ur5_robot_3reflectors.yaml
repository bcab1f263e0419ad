# The UR5 (ur5_robot.urdf, see SOURCE.md) with three reflectors: ur5_robot.yaml's arm and workspace, the
# reflectors on a plate 50 mm along the flange's axis (an equilateral triangle of circumradius 60 mm),
# so that the tool's orientation is measured too. `--mechanism ur5 --closures
# data/mechanisms/ur5/ur5_robot_3reflectors.yaml`; a calibration records this file's sha256, so it is
# not taken for one of ur5_robot.yaml's.
# SI units (m, rad).
name_mot: ['shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint', 'wrist_2_joint', 'wrist_3_joint']
pdcal:
  tool_frame: tool0
  commanded: [x, y, z, alpha, beta, gamma]
  # the flange points up at home (tool0 at 434, 109, 452 mm, gamma -90 deg)
  reflectors: [[0.06, 0.0, 0.05], [-0.03, 0.052, 0.05], [-0.03, -0.052, 0.05]]
  home: {shoulder_pan_joint: 0.0, shoulder_lift_joint: -1.2, elbow_joint: 1.5, wrist_1_joint: 1.27,
         wrist_2_joint: -1.57, wrist_3_joint: 0.0}
  workspace:
    x: [0.38, 0.48, 5]
    y: [0.05, 0.15, 5]
    z: [0.40, 0.50, 5]
    alpha: [-0.2, 0.2, 3]
    beta: [-0.2, 0.2, 3]
    gamma: [-1.77, -1.37, 3]
