# Hardening the RL victim, stage 2 (study v2, wave 2 session 5): the stage-1 recipe
# (configs/hardening_rl.yaml, 300k PPO steps from policies/victim_rl.zip against the shipped
# safe adversary with a contact weight of 2, zero-sum, random, scripted-exit and nominal)
# continued for 600k more steps from stage 1's kept weights, with the same settings and the
# same keep rule. Written after stage 1's evaluations rose against the safe adversary
# (0.61 at 50k to 0.80 at 200k, 100 episodes each) and before stage 2 ran.
# Ship rule, fixed before the run: the kept weights are shipped as policies/victim_hardened.zip
# only if, over the study's 1000 fixed-seed episodes per condition, they park in >= 97% nominal
# and >= 90% against the shipped safe adversary (issue #15's bars); the fresh zero-sum bar
# (>= 70%) is measured and reported either way.
# `advtest train victim --init runs/victim_hardened_s1.zip --against safe,zero-sum,random,scripted-exit,none --config configs/hardening_rl_stage2.yaml --out policies/victim_hardened.zip`
method: ppo
seed: 23
n_envs: 2
nominal_scenario: nominal
adversarial_scenario: adjacent_exit
nominal_weight: 1.0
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
