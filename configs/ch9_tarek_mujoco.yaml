# Section 9.4's TAREK (ch9_tarek.yaml: EKF + SMFC, position measurements) against MuJoCo: the
# planar arm with geared motors (urdf/two_link_planar_geared.xml: armature 0.12 / 0.05 kg m^2,
# damping 0.5 / 0.2 N m s/rad, motor limits 60 / 20 N m). The filter estimates p1..p4 of a
# model family the plant is no longer in (armature on M22 but not on M12), and knows nothing of
# the damping. Comparison with tarek's own plant: docs/robustness.md ("A plant nobody here wrote").
description: "Section 9.4 TAREK on MuJoCo's geared planar arm: unmodelled armature and damping"
extends: ch9_tarek.yaml
plant:
  engine: mujoco
  model: urdf/two_link_planar_geared.xml
