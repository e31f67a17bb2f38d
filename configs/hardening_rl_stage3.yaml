# Hardening the RL victim, stage 3: the shipped stage-2 weights forgot the lot family. Over 100
# episodes each without an adversary they park in 17% of south_standard, 10% of east_start, 57%
# of wide_slots and 77% of narrow_aisle (the RL victim: 99.5-100%), and in 0.5% of a south-row
# scenario written outside the repository: stages 1 and 2 saw only `nominal` and `adjacent_exit`
# (both north rows). Stage 3 continues from stage 2's weights for 600k PPO steps with the same
# settings and adversaries, but its unattacked episodes are drawn from the whole victim family
# (`scenarios/family`) and weighted 4 against 1 for each adversary kind (half the episodes),
# so that the victim keeps every lot while it keeps braking for the safe adversary. Its "none"
# evaluation (and the keep rule's nominal floor) is over that family mixture.
# Ship rule, fixed before the run: the kept weights replace policies/victim_hardened.zip only
# if, over 1000 episodes each, they park in >= 97% nominal and >= 90% against the shipped safe
# adversary (issue #15's bars) and, over 200 episodes per member, in >= 95% of every member of
# scenarios/family; otherwise stage 2 stays shipped, its forgetting documented.
# `advtest train victim --init policies/victim_hardened.zip --against safe,zero-sum,random,scripted-exit,none --config configs/hardening_rl_stage3.yaml --out runs/victim_hardened_s3.zip`
method: ppo
seed: 24
n_envs: 2
nominal_scenario: scenarios/family
adversarial_scenario: adjacent_exit
nominal_weight: 4.0
adversary_weight: 1.0
nominal_floor: 0.97
adversary_config: configs/adversary_harden_round.yaml
ppo:
  total_timesteps: 600000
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
