# Two neighbours, one on each side of the target, both pull out while the victim parks.
name: both_sides_exit
description: >-
  Adversaries parked in both slots next to the target (nose in or out) exit while the victim
  parks. Every adversary is driven: learned kinds share one policy, each car acting on its own
  observation.
lot:
  slot_width: 3.0
  slot_depth: 5.5
  aisle_width: 7.5
  rows:
    - {side: north, slots: 10}
target:
  row: north
  index: {randint: [2, 7]}
  alignment: {choice: [front, rear]}
adversaries:
  - slot_offset: -1
    facing: {choice: [in, out]}
  - slot_offset: 1
    facing: {choice: [in, out]}
victim:
  distance: {uniform: [10, 16]}
  lateral: {uniform: [-1.0, 1.0]}
  heading: {uniform: [-10, 10]}
episode: {timeout: 120, control_hz: 10}
success: {position: 0.5, heading: 10, speed: 0.3}
