# References an engineer reaches for, on the two-link arm of chapter 7: joint 1 answers a
# raw 30 deg step at 0.5 s, joint 2 follows a waypoint path with trapezoidal velocity
# profiles (accelerating at 500 deg/s^2, cruising within the URDF's 573 deg/s). The summary
# adds rise time, overshoot, settling time (2 %) and steady-state error per joint (for the
# waypoints: of the last move, from 2 s). PID computed torque with its three error poles
# at -8 rad/s (kd = 3p, kp = 3p^2, ki = p^3, p = 8) and Table 7.1's mass mismatch: the
# integral and the step's jump in q_ref give joint 1 an overshoot of about 29 %.
description: "Two-link arm, PID-CTC (poles at -8 rad/s), a 30 deg step on joint 1, trapezoidal waypoints on joint 2"
robot: urdf/two_link_arm.urdf
duration: 4.0
control_rate_hz: 1000
plant_step_s: 1.0e-4
trajectory:
  - type: step
    initial_deg: 0
    final_deg: 30
    time_s: 0.5
  - type: waypoints
    times_s: [0, 1, 2, 3]
    positions_deg: [0, 45, 45, -30]
    blend: trapezoidal
    max_acceleration_deg_s2: 500
controller:
  type: pid
  kp: 192
  kd: 24
  ki: 512
controller_model:
  link_masses_kg: {link1: 2.5, link2: 2.5}
