# Victim v2 (policies/victim_family.zip): imitation of the planning teacher (advtest/agents/planner.py, hybrid A* with
# Reeds-Shepp shots; privileged: it sees the whole lot) over the whole lot family and the
# shipped scenarios: behaviour cloning on teacher-driven demonstrations with DART-style action
# noise (noisy actions executed, clean teacher actions as labels), 300 per scenario. No DAgger
# round: one round of 1200 student-driven episodes labelled by this teacher took the mean
# success over the scenarios from 0.763 to 0.402 (the teacher replans from the student's
# states, and its labels there disagree with its demonstrations; docs/study_notes.md). No PPO
# fine-tuning: the shipped weights are the imitation ones, and the manifest says so. The RL
# victim trained with PPO from these weights is configs/victim_rl.yaml.
# `advtest train victim --config configs/victim_family.yaml --out policies/victim_family.zip`
seed: 7
scenarios:
  - scenarios/family/*.yaml
  - scenarios/nominal.yaml
  - scenarios/two_rows.yaml
  - scenarios/adjacent_exit.yaml      # the adversaries stay parked (they brake): the study's lot
  - scenarios/both_sides_exit.yaml
teacher: {kind: planner}
n_envs: 2
torch_threads: 2
net_arch: [256, 256]
bc:
  demo_episodes: 3600         # teacher drives with noisy execution, clean labels (300 per scenario)
  action_noise: [0.15, 0.15, 0.25, 0.0]   # std of noise on throttle, brake, steer, reverse
  dagger_rounds: 0
  dagger_episodes: 0
  epochs: 25
  batch_size: 512
  learning_rate: 0.001
  value_epochs: 5
ppo:
  total_timesteps: 0          # none: see configs/victim_rl.yaml
  learning_rate: 0.00005
  n_steps: 1024
  batch_size: 512
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.1
  ent_coef: 0.0
  log_std_init: -1.6
  checkpoint_every: 50000
eval:
  episodes: 50                # per scenario, after the fit
  every: 100000
  final_episodes: 100         # per scenario; the README's table is `advtest family`, 1000 each
