# Table 7.2, test 1: PID computed torque on the difficult trajectory (eqs. 7.1-7.3).
# Plant: Table 7.1's exact model (m1 = 3 kg, m2 = 2 kg); controller: the estimated
# model (m1 = m2 = 2.5 kg). The dissertation does not state the PID's sample rate:
# 1 kHz control, 10 kHz plant.
description: "Table 7.2 test 1: PID-CTC kp=100, kd=20, ki=500, difficult trajectory, Table 7.1 mismatch"
robot: urdf/two_link_arm.urdf
duration: 6.28
control_rate_hz: 1000
plant_step_s: 1.0e-4
trajectory:
  type: difficult
  center_deg: 15
  amplitude_deg: 5
controller:
  type: pid
  kp: 100
  kd: 20
  ki: 500
controller_model:
  link_masses_kg: {link1: 2.5, link2: 2.5}
