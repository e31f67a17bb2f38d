policies:
  victim.zip:
    sha256: 93838ecd6b3af348047e75cd6d0e711af6b346f54d1f97c3a9f929e327be3046
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 039d838eb959f94245eb779653883502b79bc827-dirty
    created: '2026-12-13T20:50:53+00:00'
    role: victim
    env_id: advtest/Parking-v0
    config: configs/victim.yaml
    command: advtest train victim --config configs/victim.yaml --out policies/victim.zip
    env_steps: 603909
    wall_time_s: 546.2
    curve: reports/training/victim_curve.csv
    eval_nominal_1000:
      episodes: 1000
      success_rate: 0.997
      by_alignment:
        front: 0.994475138121547
        rear: 1.0
      alignment_error_deg: 1.7463284414754825
      reverse_changes: 0.457
      terminations:
        success: 997
        victim_collision: 3
    net_arch:
    - 256
    - 256
