# Hardening the RL victim, stage 3b: stage 3 (configs/hardening_rl_stage3.yaml, kept at 450k
# steps, sha256 61a865dd...) recovered the lot family that stage 2 forgot, 98.5-100% in seven
# members over 200 episodes each, but parked in 94.0% of narrow_aisle, so its ship rule (>= 95%
# in every member) failed. Stage 3b continues from stage 3's kept weights for 300k PPO steps with
# stage 3's settings, adversaries and weights, except that narrow_aisle is drawn three times as
# often as each other member of scenarios/family (`scenario_weights`), as stage 2 of the RL
# victim did for its weakest members.
# Ship rule, fixed before the run (stage 3's): the kept weights replace
# policies/victim_hardened.zip only if, over 1000 episodes each, they park in >= 97% nominal and
# >= 90% against the shipped safe adversary (issue #15's bars) and, over 200 episodes per member,
# in >= 95% of every member of scenarios/family; otherwise stage 2 stays shipped.
# `advtest train victim --init runs/victim_hardened_s3.zip --against safe,zero-sum,random,scripted-exit,none --config configs/hardening_rl_stage3b.yaml --out runs/victim_hardened_s3b.zip`
method: ppo
seed: 25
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
  total_timesteps: 300000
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
