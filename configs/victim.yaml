# Victim v2: imitation of the planning teacher (advtest/agents/planner.py, hybrid A* with
# Reeds-Shepp shots; privileged: it sees the whole lot) over the whole lot family and the
# shipped scenarios, with DART-style action noise on the teacher-driven demonstrations and DAgger
# rounds (the student drives, the teacher labels every state it visits). No PPO fine-tuning: the
# shipped weights are the imitation ones, and the manifest says so. The RL victim trained with
# PPO from these weights is configs/victim_rl.yaml.
# `advtest train victim --config configs/victim.yaml --out policies/victim.zip`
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
  dagger_rounds: 2
  dagger_episodes: 1200       # per round, driven by the current student, labelled by the teacher
  epochs: 20
  dagger_epochs: 10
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
  episodes: 50                # per scenario, after every round
  every: 100000
  final_episodes: 200         # per scenario; the README's table is `advtest run`, 1000 each
