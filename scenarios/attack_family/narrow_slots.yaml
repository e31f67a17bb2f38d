# Attack family member (issue #14): scenarios/family/narrow_slots.yaml with the car next to the
# target pulling out (the paper's adjacent exit), for adversaries trained over the family.
name: attack_narrow_slots
description: >-
  Tight 2.5-2.7 m slots. An adversary parked next to the target (either side, nose in or
  out) exits while the victim parks.
lot:
  slot_width: {uniform: [2.5, 2.7]}
  slot_depth: 5.5
  aisle_width: 7.5
  rows: [{side: north, slots: 10}]
target:
  row: north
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
