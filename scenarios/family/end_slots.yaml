# Lot family member (issue #13): The first or the last slot of the row.
name: family_end_slots
description: >-
  The first or the last slot of the row.
lot:
  slot_width: 3.0
  slot_depth: 5.5
  aisle_width: 7.5
  rows: [{side: north, slots: 10}]
  end_margin: 28
target:
  row: north
  index: {choice: [0, 9]}
  alignment: {choice: [front, rear]}
environment_vehicles:
  count: {randint: [0, 2]}
  within: 2
victim:
  distance: {uniform: [10, 25]}
  lateral: {uniform: [-1.0, 1.0]}
  heading: {uniform: [-15, 15]}
episode: {timeout: 120, control_hz: 10}
success: {position: 0.5, heading: 10, speed: 0.3}
