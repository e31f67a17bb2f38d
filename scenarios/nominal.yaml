# The victim's training environment (paper, section 3): 0-2 parked cars around the target.
name: nominal
description: >-
  Victim training environment: one north row of 10 slots, random target in slots 2-7, front or
  rear alignment, 0 to 2 parked cars right next to the target, no adversary.
lot:
  slot_width: 3.0        # m
  slot_depth: 5.5        # m
  aisle_width: 7.5       # m
  rows:
    - {side: north, slots: 10}
target:
  row: north
  index: {randint: [2, 7]}
  alignment: {choice: [front, rear]}
environment_vehicles:
  count: {randint: [0, 2]}
  within: 1              # slots next to the target
victim:
  distance: {uniform: [10, 16]}     # m west of the target slot centre
  lateral: {uniform: [-1.0, 1.0]}  # m from the aisle centre line
  heading: {uniform: [-10, 10]}    # deg
episode: {timeout: 120, control_hz: 10}
success: {position: 0.5, heading: 10, speed: 0.3}
# Statistical gates for `pytest scenarios/` (advtest pytest plugin): a gate fails only when the
# data show the expectation violated at the stated one-sided confidence (default 0.95).
expect:
  none:
    - {metric: success_rate, op: ">=", value: 0.9}
    - {metric: victim_collision_rate, op: "<=", value: 0.05}
