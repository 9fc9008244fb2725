# Table 7.2, test 2: as test 1 with kp = 150, kd = 30, ki = 750.
extends: ch7_pid_test1.yaml
description: "Table 7.2 test 2: PID-CTC kp=150, kd=30, ki=750, difficult trajectory, Table 7.1 mismatch"
controller:
  kp: 150
  kd: 30
  ki: 750
