# HER + SAC on highway-env `parking-v0`, the policy advtest's highway-env bridge tests
# (policies/highway_her_sac.zip; trained by examples/highway_env/train_her_sac.py).
#
# Hyperparameters: rl-baselines3-zoo `hyperparams/her.yml`, entry `parking-v0` ("SAC
# hyperparams, her paper", before HER became SB3's HerReplayBuffer; e.g. zoo commit 00aaec23),
# which is also the HER example of SB3's documentation (docs/guide/examples.rst, "Hindsight
# Experience Replay (HER)", highway-env parking): 2e5 steps, n_sampled_goal 4, strategy
# "future", buffer 1e6, batch 256, gamma 0.95, learning rate 1e-3, net_arch [256, 256, 256].
# Everything else is SB3 2.x's SAC default (learning_starts 100, tau 0.005, train_freq 1,
# gradient_steps 1, ent_coef auto). The zoo entry sets max_episode_length: 100; highway-env
# 1.x counts `duration` in seconds at policy_frequency 5 Hz, so duration 20 s is those 100
# steps (the env's default, 100 s, would be 500 steps).
env_id: parking-v0
env_config:
  duration: 20
seed: 0
# The cited budget. On this 2-core machine, shared with other training, the run that
# produced policies/highway_her_sac.zip may have used fewer steps: `budget` below says which,
# and why, and the manifest entry records the steps actually run (env_steps).
cited_steps: 200000
budget:
  steps: 50000
  reason: >-
    a quarter of the cited 2e5 steps: a 1500-step run on this 2-core machine, niced beside
    another training run, measured 12.3 steps/s (`python examples/highway_env/train_her_sac.py
    --measure 1500`), and the run had about 70 minutes; 2e5 steps would take about 4.5 hours
    here. Train with `--steps 200000` for the cited budget.
algorithm: SAC
policy: MultiInputPolicy
sac:
  buffer_size: 1000000
  batch_size: 256
  gamma: 0.95
  learning_rate: 0.001
  policy_kwargs:
    net_arch: [256, 256, 256]
her:
  n_sampled_goal: 4
  goal_selection_strategy: future
checkpoint_every: 10000
progress_every: 2000
# Success rate in highway-env itself: deterministic actions, episodes reset with these seeds.
evaluation:
  episodes: 200
  first_seed: 100000
