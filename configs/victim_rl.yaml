# The RL victim: victim v2's network (configs/victim_family.yaml, imitation of the planning teacher)
# trained further with PPO on the true reward R_V over the same scenarios, each episode's
# scenario drawn uniformly. Kept: the last weights (a rule fixed here before training, so that
# every PPO update reaches the shipped policy, whatever the evaluations say); the periodic
# evaluations are in its curve. The paper's victim is a DRL policy: this one lets users compare
# how an imitation victim and an RL victim fail under attack.
# `advtest train victim --config configs/victim_rl.yaml --init policies/victim_family.zip --out policies/victim_rl.zip`
seed: 8
scenarios:
  - scenarios/family/*.yaml
  - scenarios/nominal.yaml
  - scenarios/two_rows.yaml
  - scenarios/adjacent_exit.yaml
  - scenarios/both_sides_exit.yaml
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
  episodes: 30                # per scenario, every 250k PPO steps (the curve; not a selection)
  every: 250000
  final_episodes: 200
