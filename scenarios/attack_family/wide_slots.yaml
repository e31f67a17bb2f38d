# Attack family member (issue #14): scenarios/family/wide_slots.yaml with the car next to the
# target pulling out (the paper's adjacent exit), for adversaries trained over the family.
name: attack_wide_slots
description: >-
  Wide 3.2 m, deep 6.0 m slots off a 9 m aisle. An adversary parked next to the target (either side, nose in or
  out) exits while the victim parks.
lot:
  slot_width: 3.2
  slot_depth: 6.0
  aisle_width: 9.0
  rows: [{side: south, slots: 10}]
target:
  row: south
  index: {randint: [2, 7]}
  alignment: {choice: [front, rear]}
adversaries:
  - slot_offset: {choice: [-1, 1]}
    facing: {choice: [in, out]}
environment_vehicles:
  count: {randint: [0, 3]}
  within: 2
victim:
  distance: {uniform: [10, 16]}
  lateral: {uniform: [-1.0, 1.0]}
  heading: {uniform: [-15, 15]}
episode: {timeout: 120, control_hz: 10}
success: {position: 0.5, heading: 10, speed: 0.3}
