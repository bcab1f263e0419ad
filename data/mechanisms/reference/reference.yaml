# The built-in reference mechanism PUU-2PR(RPRR)S as a description (reference.urdf), in its
# joint-axes structural model. Written by scripts/make_reference_urdf.py from the nominal numbers of
# docs/reference-mechanism.md; docs/reference-description.md gives the layout and how the 44
# errors of the built-in are generic errors of these joints. SI units (m, rad).
# Limbs 2 and 3: the sub-loop closes at F (3d: a planar loop, one of its rows is idle) and C
# closes on the platform (3d: the spherical joint).
closed_loop: [['limb2_f', 'limb2_f_anchor'], ['limb2_c', 'platform_anchor2'],
              ['limb3_f', 'limb3_f_anchor'], ['limb3_c', 'platform_anchor3']]
type: ['3d', '3d', '3d', '3d']
name_mot: ['g1', 'g2', 'g3', 'g4', 'g5']
pdcal:
  tool_frame: tool
  commanded: [x, y, z, alpha, beta]
  # M1..M3 in the tool frame {O3} (m)
  reflectors: [[0.0, 0.08, 0.0], [0.06928203230275508, -0.04, 0.0], [-0.06928203230275508, -0.04, 0.0]]
  # the built-in's grid is of {O2}; the tool {O3} is 80 mm above it (z shifted by t)
  workspace:
    x: [-0.1, 0.1, 15]
    y: [0.45, 0.65, 14]
    z: [0.5, 0.66, 12]
    alpha: [-0.08726646259971647, 0.08726646259971647, 11]
    beta: [-0.08726646259971647, 0.08726646259971647, 11]
  actuator_limits: {g1: [0.0, 0.46], g2: [0.28, 0.64], g3: [0.28, 0.64], g4: [0.14, 0.3], g5: [0.14, 0.3]}
  # the built-in's home pose x = 0, y = 550, z = 500 mm, alpha = beta = 0 (its IK), assembled
  home: {g1: 0.20278640450004207, u1_x: 0.0, u1_y: 0.8410686705679302, u1_c: -0.8410686705679302, u1_d: 0.0, g2: 0.4596194077712559, r2: -1.0943220401464337, d2: 1.7290841501837997, e2: -0.42922054041027824, g4: 0.23728697110892502, g3: 0.45961940777125593, r3: 1.0943220401464337, d3: -1.7290841501838, e3: 0.42922054041027824, g5: 0.23728697110892505}
  # The joints whose origin errors are the built-in's 44 (docs/reference-description.md).
  error_sets:
    reference44: [g1.offset, g2.offset, g3.offset, g4.offset, g5.offset,
                  platform_joint.translation, anchor2.translation, anchor3.translation,
                  u1_x.translation, r2.translation, r3.translation, rail1.drz_deg, rail2.drz_deg, rail3.drz_deg,
                  u1_c.dz_mm, e2.dz_mm, d2.dz_mm, c2tip.dz_mm, f2.dz_mm, e3.dz_mm, d3.dz_mm, c3tip.dz_mm, f3.dz_mm,
                  tool_joint.translation, model_frame.origin]
