# The paper's benchmark with the contact strategy: creep on to the structure, switch on contact.
extends: brun2000
name: contact
description: "The paper's cycle, switching on sensed contact after a 0.5 mm/s approach (soft landing)"
references:
  switch:
    strategy: contact
    approach_speed_m_s: 0.0005
    contact_detect_n: 5.0
