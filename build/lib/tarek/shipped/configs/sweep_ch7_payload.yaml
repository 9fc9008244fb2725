description: >-
  Section 7.2.3: SMC against SMFC carrying a payload on link 2 of 0 to 3 kg, picked up at 0.5 to
  4 s and put down at 5 s. Both controllers' gains carry the dissertation's 2.3 kg payload
  allowance; 2.5 and 3 kg exceed it.
experiment: [ch7_smc_payload, ch7_smfc_payload]
grid:
  events.0.mass_kg: [0.0, 0.5, 1.0, 1.5, 2.0, 2.3, 2.5, 3.0]
  events.0.start_s: [0.5, 1.0, 2.0, 3.0, 4.0]
