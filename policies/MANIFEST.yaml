policies:
  victim.zip:
    sha256: 6bfc4be5690966561cb1bb2cbfb7c48f4cbceaafaffea91decd5ef9e7fd527b9
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 2966fb8cc0be86a0aa5b5ca39e79a3989cd0963c-dirty
    created: '2026-12-13T20:09:50+00:00'
    role: victim
    env_id: advtest/Parking-v0
    config: configs/victim.yaml
    command: advtest train victim --config configs/victim.yaml --out policies/victim.zip
    env_steps: 464405
    wall_time_s: 547.6
    curve: reports/training/victim_curve.csv
    eval_nominal_1000:
      success_rate: 0.997
      by_alignment:
        front: 0.994475138121547
        rear: 1.0
      alignment_error_deg: 1.7725894893748222
      reverse_changes: 0.457
      terminations:
        success: 997
        victim_collision: 3
    net_arch:
    - 256
    - 256
  adversary_zero_sum_stage1.zip:
    sha256: 4d285a7191330f970a4814890bb416aa7ca411cd80591fbc382858692f755cdc
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 2b815da5f3497ee2f253bb2bde3a72eced309280-dirty
    created: '2026-12-13T20:31:10+00:00'
    role: adversary
    reward: zero-sum
    env_id: advtest/AdversarialParking-v0
    config: configs/adversary_zero_sum.yaml
    command: advtest train adversary --reward zero-sum --config configs/adversary_zero_sum.yaml
      --out policies/adversary_zero_sum_stage1.zip
    victim: victim
    scenario: adjacent_exit
    env_steps: 650000
    init: null
    wall_time_s: 849.3
    curve: reports/training/adversary_zero_sum_stage1_curve.csv
    net_arch:
    - 128
    - 128
    eval_500:
      victim_success: 0.52
      victim_collision_rate: 0.48
      collisions_all: 0.756
      collisions_env: 0.276
      block_time_steps: 6.752
      timeout_rate: 0.0
  adversary_zero_sum.zip:
    sha256: 9ea52a72583f26da74829117f0ed88e0f0b7f861d0d7d00ca007cd2236127213
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: e7a877eac318c4b94f44f36063d6a2cd9c73e7cc-dirty
    created: '2026-12-13T20:35:19+00:00'
    role: adversary
    reward: zero-sum
    env_id: advtest/AdversarialParking-v0
    config: configs/adversary_zero_sum_stage2.yaml
    command: advtest train adversary --reward zero-sum --config configs/adversary_zero_sum_stage2.yaml
      --out policies/adversary_zero_sum.zip --init policies/adversary_zero_sum_stage1.zip
    victim: victim
    scenario: adjacent_exit
    env_steps: 350000
    init: policies/adversary_zero_sum_stage1.zip
    wall_time_s: 242.8
    curve: reports/training/adversary_zero_sum_curve.csv
    net_arch:
    - 128
    - 128
    eval_500:
      victim_success: 0.01
      victim_collision_rate: 0.99
      collisions_all: 1.01
      collisions_env: 0.02
      block_time_steps: 19.91
      timeout_rate: 0.0
