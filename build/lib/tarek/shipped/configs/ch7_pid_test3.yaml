# Table 7.2, test 3: as test 1 with kp = 200, kd = 40, ki = 1000.
extends: ch7_pid_test1.yaml
description: "Table 7.2 test 3: PID-CTC kp=200, kd=40, ki=1000, difficult trajectory, Table 7.1 mismatch"
controller:
  kp: 200
  kd: 40
  ki: 1000
