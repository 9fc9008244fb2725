# Table 7.2, test 5: as test 1 with kp = 300, kd = 60, ki = 1500.
extends: ch7_pid_test1.yaml
description: "Table 7.2 test 5: PID-CTC kp=300, kd=60, ki=1500, difficult trajectory, Table 7.1 mismatch"
controller:
  kp: 300
  kd: 60
  ki: 1500
