# Section 7.2.3, test of payloads: as ch7_smc, and the plant's link 2 carries 2.3 kg more
# from 2 s to 5 s (m2 = 4.3 kg, "three times the weight of the uncertainty"). The
# controller's gains are computed with a 2.3 kg payload allowance on link 2, so that
# the boundary-layer bound |e| <= n / lambda still holds while it is carried.
description: "Section 7.2.3: SMC with +2.3 kg on link 2 from 2 s to 5 s, gains with payload allowance, 10 kHz"
extends: ch7_smc.yaml
controller:
  bounds:
    payload_kg: {link2: 2.3}
events:
  - {type: payload, link: link2, mass_kg: 2.3, start_s: 2.0, end_s: 5.0}
