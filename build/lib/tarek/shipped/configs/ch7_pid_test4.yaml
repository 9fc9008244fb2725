# Table 7.2, test 4: as test 1 with kp = 250, kd = 50, ki = 1250.
extends: ch7_pid_test1.yaml
description: "Table 7.2 test 4: PID-CTC kp=250, kd=50, ki=1250, difficult trajectory, Table 7.1 mismatch"
controller:
  kp: 250
  kd: 50
  ki: 1250
