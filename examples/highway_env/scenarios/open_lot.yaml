# nominal with a 20 m aisle and no parked car: how the highway-env policy parks in advtest
# when the lot is as open as highway-env's (examples/highway_env/publish.sh).
name: open_lot
description: >-
  nominal's lot with a 20 m aisle and no parked car: one north row of 10 slots, random target
  in slots 2-7, front or rear alignment, no adversary.
lot:
  slot_width: 3.0        # m
  slot_depth: 5.5        # m
  aisle_width: 20.0      # m: far wider than any lot, room for highway-env's turning circle
  rows:
    - {side: north, slots: 10}
target:
  row: north
  index: {randint: [2, 7]}
  alignment: {choice: [front, rear]}
environment_vehicles:
  count: 0
  within: 1              # slots next to the target
victim:
  distance: {uniform: [10, 16]}     # m west of the target slot centre
  lateral: {uniform: [-1.0, 1.0]}  # m from the aisle centre line
  heading: {uniform: [-10, 10]}    # deg
episode: {timeout: 120, control_hz: 10}
success: {position: 0.5, heading: 10, speed: 0.3}
