closed_loop: [['closedloop1_A', 'closedloop1_B']]
type: ['6d']
name_mot: ['mot1', 'mot2']
# pdcal's additions (SOURCE.md): one of the two revolute joints at the 6d cut fixed, and the pdcal: map.
joint_name: ['closedloop1_B']
joint_type: ['FIXED']
pdcal:
  tool_frame: effector
  # the linkage moves in the world's y-z plane; at home the effector is at y 22 mm, z -917 mm
  commanded: [y, z]
  reflectors: [[0.0, 0.0, 0.0]]
  workspace:
    y: [-0.01, 0.05, 5]
    z: [-0.91, -0.85, 5]
