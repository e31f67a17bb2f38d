# Generalisation beyond the paper: the lot itself varies, and the target may be on either side.
name: two_rows
description: >-
  Two facing rows with varying slot and aisle widths; the target is in either row and an
  adversary next to it pulls out, with a parked car on the other side.
lot:
  slot_width: {uniform: [2.5, 3.0]}
  slot_depth: 5.5
  aisle_width: {uniform: [6.5, 7.5]}
  rows:
    - {side: north, slots: 10}
    - {side: south, slots: 10}
target:
  row: {choice: [north, south]}
  index: {randint: [2, 7]}
  alignment: {choice: [front, rear]}
adversaries:
  - slot_offset: {choice: [-1, 1]}
    facing: {choice: [in, out]}
environment_vehicles:
  count: 1
  within: 1
victim:
  distance: {uniform: [8, 14]}
  lateral: {uniform: [-1.0, 1.0]}
  heading: {uniform: [-10, 10]}
episode: {timeout: 120, control_hz: 10}
success: {position: 0.5, heading: 10, speed: 0.3}
