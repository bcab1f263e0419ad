# A 6-UPS Gough-Stewart platform (hexapod.urdf, written by scripts/make_hexapod_urdf.py).
# Extended-URDF keys as Gepetto's example-parallel-robots spells them; SI units (m, rad).
# Legs 2..6 close on the platform's anchors in position (3d: a spherical joint at each cut);
# leg 1 carries the platform through the spherical joint s1_x, s1_y, s1_z.
closed_loop: [['leg2_tip', 'platform_anchor2'], ['leg3_tip', 'platform_anchor3'], ['leg4_tip', 'platform_anchor4'],
              ['leg5_tip', 'platform_anchor5'], ['leg6_tip', 'platform_anchor6']]
type: ['3d', '3d', '3d', '3d', '3d']
name_mot: ['leg1', 'leg2', 'leg3', 'leg4', 'leg5', 'leg6']
pdcal:
  tool_frame: tool
  commanded: [x, y, z, alpha, beta, gamma]
  # three tracker reflectors on the platform, in the tool frame (m)
  reflectors: [[0.2, 0.0, 0.0], [-0.1, 0.17, 0.0], [-0.1, -0.17, 0.0]]
  # the tool is 0.8 m above the base at home
  workspace:
    x: [-0.05, 0.05, 5]
    y: [-0.05, 0.05, 5]
    z: [0.75, 0.85, 5]
    alpha: [-0.0873, 0.0873, 3]
    beta: [-0.0873, 0.0873, 3]
    gamma: [-0.0873, 0.0873, 3]
  # The classic error set of a Gough-Stewart platform (docs/mechanisms.md): the base joint centres
  # (u{k}_x's origins), the platform joint centres (anchor{k}'s origins; leg 1's is the origin of
  # platform_joint, which carries the platform from leg 1's spherical joint), the leg offsets. 42
  # errors, 36 identifiable: the tracker's pose takes the base frame's 6. `pdcal identifiability
  # --mechanism hexapod --error-set classic`; without --error-set, every generic error (full).
  error_sets:
    classic: [u1_x.translation, u2_x.translation, u3_x.translation, u4_x.translation, u5_x.translation,
              u6_x.translation, platform_joint.translation, anchor2.translation, anchor3.translation,
              anchor4.translation, anchor5.translation, anchor6.translation,
              leg1.offset, leg2.offset, leg3.offset, leg4.offset, leg5.offset, leg6.offset]
