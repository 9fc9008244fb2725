# Section 9.4 with a richer trajectory: as ch9_tarek, but the joints follow different
# two-harmonic motions with q2 sweeping -85 to 16 deg, so that cos q2 and sin q2 and both
# velocities vary independently and all four parameters p1..p4 become identifiable
# (the difficult trajectory moves both joints alike over [5, 25] deg; see
# docs/reproduction.md, chapter IX). Starts at rest (cosines only).
description: "TAREK on an exciting trajectory: all four p1..p4 converge"
extends: ch9_tarek.yaml
duration: 10.0
trajectory:
  - {type: fourier, frequency_hz: 0.2, cos_deg: [40, 10]}
  - {type: fourier, frequency_hz: 0.3, cos_deg: [50, -15], offset_deg: -20}
