policies:
  victim.zip:
    sha256: ddfa5bdf63f111503e472733d559d73cd8728bec85c62422030fc7efa9f99d36
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 75dae523ab63ef8b2e649db9e70e7ed9f3ab135e
    env_version: 1
    created: '2026-12-16T03:38:07+00:00'
    role: victim
    env_id: advtest/Parking-v1
    config: configs/victim.yaml
    command: advtest train victim --config configs/victim.yaml --out policies/victim.zip
    env_steps: 464156
    wall_time_s: 964.3
    curve: reports/training/victim_curve.csv
    eval_nominal_1000:
      episodes: 1000
      success_rate: 0.997
      by_alignment:
        front: 0.994475138121547
        rear: 1.0
      alignment_error_deg: 1.8523018378239433
      reverse_changes: 0.457
      terminations:
        success: 997
        victim_collision: 3
    net_arch:
    - 256
    - 256
    training: imitation (BC + DAgger) then PPO fine-tuning
    method:
      imitation: behaviour cloning on 600 noisy demonstrations of the scripted parker,
        then 2 DAgger rounds of 300 episodes
      ppo_fine_tuning_steps_run: 200000
      ppo_steps_in_kept_weights: 100000
      kept_checkpoint: ppo after 100000 PPO steps
  adversary_zero_sum.zip:
    sha256: 5cbc59ada17ed086c2bd62e15efb3dde7a928d1f636cdcf0e4fe42c2955602f4
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 23a54251d3771f6ac58649481e99b058ac853d69
    env_version: 1
    created: '2026-12-16T03:49:22+00:00'
    role: adversary
    reward: zero-sum
    env_id: advtest/AdversarialParking-v1
    config: configs/adversary_zero_sum.yaml
    command: advtest train adversary --reward zero-sum --config configs/adversary_zero_sum.yaml
      --victim victim --scenario adjacent_exit --out policies/adversary_zero_sum.zip
    victim: victim
    scenario: adjacent_exit
    kept_checkpoint:
      env_steps: 100000
      rule: lowest victim success among the periodic evaluations
      exploration: gSDE (sde_sample_freq 16); shipped as the plain deterministic MLP
    env_steps: 300000
    init: null
    wall_time_s: 247.4
    curve: reports/training/adversary_zero_sum_curve.csv
    net_arch:
    - 128
    - 128
    eval_500:
      victim_success: 0.03
      adversary_victim_contact_rate: 0.97
      victim_collision_rate: 0.97
      collisions_all: 1.348
      collisions_env: 0.37
      block_time_steps: 12.858
      timeout_rate: 0.0
  adversary_safe.zip:
    sha256: efe371aed6fd448b87a199f4d1dad5a54f9a4358b0c9fbd36b444393e57c8c6c
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 24950f5e6545d80c07699810d1cf64a2e832c7ea
    env_version: 1
    created: '2026-12-16T03:54:10+00:00'
    role: adversary
    reward: safe
    env_id: advtest/AdversarialParking-v1
    config: configs/adversary_safe.yaml
    command: advtest train adversary --reward safe --config configs/adversary_safe.yaml
      --victim victim --scenario adjacent_exit --out policies/adversary_safe.zip --init
      policies/adversary_zero_sum.zip
    victim: victim
    scenario: adjacent_exit
    kept_checkpoint:
      env_steps: 20000
      rule: lowest victim success among the periodic evaluations with collisions_env
        <= 0.15
      exploration: gSDE (sde_sample_freq 16); shipped as the plain deterministic MLP
    env_steps: 200000
    init: policies/adversary_zero_sum.zip
    wall_time_s: 185.1
    curve: reports/training/adversary_safe_curve.csv
    net_arch:
    - 128
    - 128
    eval_500:
      victim_success: 0.19
      adversary_victim_contact_rate: 0.8
      victim_collision_rate: 0.81
      collisions_all: 0.802
      collisions_env: 0.002
      block_time_steps: 12.756
      timeout_rate: 0.0
