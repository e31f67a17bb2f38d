# The RL victim, stage 3b (the second stage-3 attempt): the stage-3 attempt's weights
# (configs/victim_rl_stage3.yaml from stage 2, 1 M PPO steps with alignment_bonus 1.0, sha256
# 6ad0e840...: A_err on successes 0.45-1.25 deg in every family member, but victim collisions up
# to 4.5% and narrow_aisle success 95.5% [94.0, 96.6], so its ship rule failed and it was not
# shipped) trained on with PPO for 1 M more steps. Its bonus made a success worth up to 2 and a
# collision still -1; here the alignment bonus is halved and a collision costs 1 more, so a
# collision costs at least as much as any success earns.
# Rules fixed before this run:
# - weights: 3 for the members whose victim collisions exceeded 1% in that attempt's
#   1000-episode family run (east_start 2.9%, narrow_aisle 4.5%, south_standard 2.4%), 1 else;
# - kept: the last weights;
# - shipped as policies/victim_rl.zip only if `advtest family` (1000 episodes per member, fixed
#   seeds) keeps every member at success >= 97% with its lower 95% bound >= 95%; otherwise
#   stage 2 stays and this run is reported as an attempt.
# `advtest train victim --config configs/victim_rl_stage3b.yaml --init <stage-3 attempt zip> --out policies/victim_rl.zip`
seed: 11
scenarios:
  - scenarios/family/*.yaml
  - scenarios/nominal.yaml
  - scenarios/two_rows.yaml
  - scenarios/adjacent_exit.yaml
  - scenarios/both_sides_exit.yaml
scenario_weights:
  east_start: 3
  narrow_aisle: 3
  south_standard: 3
shaping:
  alignment_bonus: 0.5
  collision_penalty: 1.0
n_envs: 2
torch_threads: 1
net_arch: [256, 256]
keep: last
ppo:
  total_timesteps: 1000000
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
