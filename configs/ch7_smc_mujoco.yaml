# Section 7.2.2's SMC (ch7_smc.yaml, 10 kHz) against MuJoCo: the chapter-VII arm with geared motors
# (urdf/two_link_arm_geared.xml: armature 0.12 / 0.05 kg m^2, damping 0.5 / 0.2 N m s/rad,
# motor limits 60 / 20 N m at the joints) that neither the URDF nor the gains' bounds know.
# Only the plant changes. Comparison with tarek's own plant and the boundary layer:
# docs/robustness.md ("A plant nobody here wrote").
description: "Section 7.2.2 SMC on MuJoCo's geared chapter-VII arm: unmodelled armature and damping"
extends: ch7_smc.yaml
plant:
  engine: mujoco
  model: urdf/two_link_arm_geared.xml
