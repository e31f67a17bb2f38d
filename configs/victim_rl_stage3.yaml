# The RL victim, stage 3: the stage-2 RL victim (configs/victim_rl_stage2.yaml, 2,502,656 PPO steps,
# sha256 612bc14e...) trained on with PPO for 1 M more steps, same scenarios, with one training
# shaping term outside R_V: a successful step earns `alignment_bonus` x (1 - heading error /
# heading tolerance) more (issue #13: A_err on successes was 3.0-4.3 deg against a 3 deg goal;
# R_V pays +1 for any success inside the 10 deg tolerance, so nothing asked for better).
# Rules fixed before this run:
# - weights: 3 for narrow_aisle (the one member whose victim collisions exceeded 1%: 2.0% in
#   reports/family), 1 for the others;
# - kept: the last weights (as stages 1 and 2);
# - shipped as policies/victim_rl.zip only if `advtest family` (1000 episodes per member, fixed
#   seeds) keeps every member at success >= 97% with its lower 95% bound >= 95%; otherwise
#   stage 2 stays and this run is reported as an attempt.
# `advtest train victim --config configs/victim_rl_stage3.yaml --init <stage-2 zip> --out policies/victim_rl.zip`
seed: 10
scenarios:
  - scenarios/family/*.yaml
  - scenarios/nominal.yaml
  - scenarios/two_rows.yaml
  - scenarios/adjacent_exit.yaml
  - scenarios/both_sides_exit.yaml
scenario_weights:
  narrow_aisle: 3
shaping:
  alignment_bonus: 1.0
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
