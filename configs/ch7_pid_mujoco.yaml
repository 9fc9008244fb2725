# Table 7.2 test 1's PID computed torque against MuJoCo: the chapter-VII arm with geared motors
# (urdf/two_link_arm_geared.xml, 100:1 harmonic drives: armature 0.12 / 0.05 kg m^2, damping
# 0.5 / 0.2 N m s/rad, motor limits 60 / 20 N m at the joints) that neither the URDF nor the
# controller's model has. The pipeline is ch7_pid_test1's; only the plant changes. Comparison
# with tarek's own plant: docs/robustness.md ("A plant nobody here wrote").
description: "Table 7.2 test 1 (PID-CTC) on MuJoCo's geared chapter-VII arm: unmodelled armature and damping"
extends: ch7_pid_test1.yaml
plant:
  engine: mujoco
  model: urdf/two_link_arm_geared.xml
