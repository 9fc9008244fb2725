description: >-
  The chapter-VII controllers (PID, SMC, SMFC) on MuJoCo's geared arm
  (urdf/two_link_arm_geared.xml) over a range of the armature and damping their models do not
  have: from none to 30x the motors' 0.12 / 0.05 kg m^2 and 10x their 0.5 / 0.2 N m s/rad.
  docs/robustness.md ("A plant nobody here wrote") reads sweep.json.
experiment: [ch7_pid_mujoco, ch7_smc_mujoco, ch7_smfc_mujoco]
grid:
  plant.armature: [[0.0, 0.0], [0.12, 0.05], [0.36, 0.15], [1.2, 0.5], [3.6, 1.5]]
  plant.damping: [[0.0, 0.0], [0.5, 0.2], [5.0, 2.0]]
