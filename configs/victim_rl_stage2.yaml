# The RL victim, stage 2: the stage-1 RL victim (configs/victim_rl.yaml: 1,001,472 PPO steps from
# victim v2's imitation weights, sha256 ccd448e9...) trained on with PPO for 1.5 M more steps on
# the same scenarios and reward, with the draw skewed towards the members it parked worst.
# Rule for the weights, fixed before this run: weight 3 for every member below 90% success in
# reports/family (1000 episodes, stage-1 victim: east_start 69.3, south_standard 68.7,
# wide_slots 76.7, two_rows_any 79.8, narrow_aisle 86.7), 1 for the others. Kept: the last
# weights (as stage 1), so every PPO update reaches the shipped policy.
# `advtest train victim --config configs/victim_rl_stage2.yaml --init <stage-1 zip> --out policies/victim_rl.zip`
seed: 9
scenarios:
  - scenarios/family/*.yaml
  - scenarios/nominal.yaml
  - scenarios/two_rows.yaml
  - scenarios/adjacent_exit.yaml
  - scenarios/both_sides_exit.yaml
scenario_weights:
  east_start: 3
  south_standard: 3
  wide_slots: 3
  two_rows_any: 3
  narrow_aisle: 3
n_envs: 2
torch_threads: 1
net_arch: [256, 256]
keep: last
ppo:
  total_timesteps: 1500000
  learning_rate: 0.0001
  n_steps: 2048               # x 2 envs = 4096 samples per rollout
  batch_size: 512
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.1
  ent_coef: 0.0
  log_std_init: -1.6
  checkpoint_every: 50000
eval:
  episodes: 30                # per scenario, every 500k PPO steps (the curve; not a selection)
  every: 500000
  final_episodes: 200
