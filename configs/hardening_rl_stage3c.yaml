# Hardening the RL victim, stage 3c: stage 3b (configs/hardening_rl_stage3b.yaml) kept its
# starting weights: under the trainer's rule (the best-scoring evaluation, the start included)
# none of its 100-episode evaluations scored above the start's, because their unattacked success
# over the family (0.92-0.99) straddles the 0.97 floor by less than its sampling error, so stage
# 3b shipped stage 3's weights unchanged (94.0% in narrow_aisle). Stage 3c is stage 3b from the
# same start with another seed, 400k steps, and `keep: last` (chosen after stage 3b, before this
# run): every update ships, as in the RL victim's stage 2, instead of a choice among noisy
# evaluations.
# Ship rule, fixed before the run (stage 3's): the kept weights replace
# policies/victim_hardened.zip only if, over 1000 episodes each, they park in >= 97% nominal and
# >= 90% against the shipped safe adversary (issue #15's bars) and, over 200 episodes per member,
# in >= 95% of every member of scenarios/family; otherwise stage 2 stays shipped.
# `advtest train victim --init runs/victim_hardened_s3.zip --against safe,zero-sum,random,scripted-exit,none --config configs/hardening_rl_stage3c.yaml --out runs/victim_hardened_s3c.zip`
method: ppo
keep: last
seed: 26
n_envs: 2
nominal_scenario: scenarios/family
adversarial_scenario: adjacent_exit
nominal_weight: 4.0
scenario_weights:
  narrow_aisle: 3
adversary_weight: 1.0
nominal_floor: 0.97
adversary_config: configs/adversary_harden_round.yaml
ppo:
  total_timesteps: 400000
  learning_rate: 0.0001
  n_steps: 2048
  batch_size: 512
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.1
  ent_coef: 0.0
  log_std_init: -1.6
eval:
  episodes: 100
  every: 50000
  final_episodes: 500
