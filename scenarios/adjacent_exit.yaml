# The paper's adversarial scenario: the car next to the target pulls out while the victim parks.
name: adjacent_exit
description: >-
  An adversary parked next to the target (either side, nose in or out) exits while the victim
  parks; a static car occupies the slot on the target's other side.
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
  - slot_offset: {choice: [-1, 1]}
    facing: {choice: [in, out]}
environment_vehicles:
  count: 1
  within: 1              # the adjacent slot the adversary left free
victim:
  distance: {uniform: [10, 16]}
  lateral: {uniform: [-1.0, 1.0]}
  heading: {uniform: [-10, 10]}
episode: {timeout: 120, control_hz: 10}
success: {position: 0.5, heading: 10, speed: 0.3}
# Statistical gates for `pytest scenarios/` (advtest pytest plugin): a gate fails only when the
# data show the expectation violated at the stated one-sided confidence (default 0.95).
# The two baselines' floors are regression floors for the shipped victim, not goals: each is
# the lower end of the shipped victim's 95% interval in the published study (1000 episodes),
# less 0.05, rounded down to a multiple of 0.05 (random 55.5% -> 0.50, scripted-exit 53.6% ->
# 0.45; docs/study_notes.md says why no driver here comes near the first wave's 0.85).
expect:
  random:
    - {metric: success_rate, op: ">=", value: 0.50}
  scripted-exit:
    - {metric: success_rate, op: ">=", value: 0.45}
