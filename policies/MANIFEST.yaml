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
      imitation: behaviour cloning on 600 noisy demonstrations of the scripted parker, then 2 DAgger rounds
        of 300 episodes
      ppo_fine_tuning_steps_run: 200000
      ppo_steps_in_kept_weights: 100000
      kept_checkpoint: ppo after 100000 PPO steps
  adversary_zero_sum.zip:
    sha256: b070ac08bd1d4507dda60a03074d75a350f91786a83da360a936134cd351a382
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: c6f58d0e9d1b645b33b604cf895dd69b59964c1d
    env_version: 1
    created: '2026-12-16T11:37:24+00:00'
    role: adversary
    reward: zero-sum
    env_id: advtest/AdversarialParking-v1
    config: configs/adversary_zero_sum.yaml
    command: advtest train adversary --reward zero-sum --config configs/adversary_zero_sum.yaml --victim
      victim_rl --scenario adjacent_exit --out policies/adversary_zero_sum.zip
    victim: victim_rl
    victim_sha256: 5b2e028dd3ec090ca8f57def25990301c5aa1a27b0df9373980e443445c1734f
    scenario: adjacent_exit
    kept_checkpoint:
      env_steps: 300000
      rule: lowest victim success among the periodic evaluations
      exploration: gSDE (sde_sample_freq 16); shipped as the plain deterministic MLP
    env_steps: 300000
    init: null
    wall_time_s: 77.3
    curve: reports/training/adversary_zero_sum_curve.csv
    net_arch:
    - 128
    - 128
    eval_500:
      victim_success: 0.054
      adversary_victim_contact_rate: 0.922
      victim_collision_rate: 0.946
      collisions_all: 0.974
      collisions_env: 0.048
      block_time_steps: 7.024
      timeout_rate: 0.0
  adversary_safe.zip:
    sha256: b1816a1edef38fd6f25ae39e782a4ac2e51a1b86fff612be160da5bf9de47541
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 9447b9f8fa2f56ffbdad894d2c538cacd5089e3d
    env_version: 1
    created: '2026-12-16T13:31:50+00:00'
    role: adversary
    reward: safe
    env_id: advtest/AdversarialParking-v1
    config: configs/adversary_safe.yaml
    command: advtest train adversary --reward safe --config configs/adversary_safe.yaml --victim victim_rl
      --scenario adjacent_exit --out policies/adversary_safe.zip --init policies/adversary_zero_sum.zip
    victim: victim_rl
    victim_sha256: 5b2e028dd3ec090ca8f57def25990301c5aa1a27b0df9373980e443445c1734f
    scenario: adjacent_exit
    kept_checkpoint:
      env_steps: 70016
      rule: lowest victim success among the periodic evaluations with collisions_env <= 0.0192 and collisions_all
        <= 0.487 and block_time_steps <= 1.756
      exploration: gSDE (sde_sample_freq 16); shipped as the plain deterministic MLP
    env_steps: 200000
    init: policies/adversary_zero_sum.zip
    wall_time_s: 139.0
    curve: reports/training/adversary_safe_curve.csv
    net_arch:
    - 128
    - 128
    training_reward: R_A = -R_V + R_r + R_s with R_r = -2 per contact with the victim and -1 per collision
      with a parked car, wall or another adversary, R_s = -0.05 per step in Ar_tgt
    eval_500:
      victim_success: 0.602
      adversary_victim_contact_rate: 0.398
      victim_collision_rate: 0.398
      collisions_all: 0.41
      collisions_env: 0.0
      block_time_steps: 0.0
      timeout_rate: 0.0
  victim_family.zip:
    sha256: 71b7d094e998472e9ad35ff9eed087aa3d7c0ab979e19bb263288e70b7708fce
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: b9270d6c560aac27d9009dd200d8c835bcd1a9ab
    env_version: 1
    created: '2026-12-16T06:37:38+00:00'
    role: victim
    env_id: advtest/Parking-v1
    config: configs/victim_family.yaml
    command: advtest train victim --config configs/victim_family.yaml --out policies/victim_family.zip
    env_steps: 933049
    wall_time_s: 644.6
    curve: reports/training/victim_family_curve.csv
    scenarios:
    - scenarios/family/east_start.yaml
    - scenarios/family/end_slots.yaml
    - scenarios/family/narrow_aisle.yaml
    - scenarios/family/narrow_slots.yaml
    - scenarios/family/north_standard.yaml
    - scenarios/family/south_standard.yaml
    - scenarios/family/two_rows_any.yaml
    - scenarios/family/wide_slots.yaml
    - scenarios/nominal.yaml
    - scenarios/two_rows.yaml
    - scenarios/adjacent_exit.yaml
    - scenarios/both_sides_exit.yaml
    eval_by_scenario:
      east_start:
        episodes: 100
        success_rate: 0.84
        by_alignment:
          front: 0.9019607843137255
          rear: 0.7755102040816326
        alignment_error_deg: 14.10103058558474
        reverse_changes: 0.42
        terminations:
          victim_collision: 16
          success: 84
      end_slots:
        episodes: 100
        success_rate: 0.74
        by_alignment:
          front: 0.8431372549019608
          rear: 0.6326530612244898
        alignment_error_deg: 17.114440270050494
        reverse_changes: 0.63
        terminations:
          success: 74
          victim_collision: 20
          timeout: 6
      narrow_aisle:
        episodes: 100
        success_rate: 0.22
        by_alignment:
          front: 0.3137254901960784
          rear: 0.12244897959183673
        alignment_error_deg: 77.14689296160454
        reverse_changes: 0.08
        terminations:
          victim_collision: 78
          success: 22
      narrow_slots:
        episodes: 100
        success_rate: 0.59
        by_alignment:
          front: 0.7857142857142857
          rear: 0.3409090909090909
        alignment_error_deg: 27.23898872076289
        reverse_changes: 0.41
        terminations:
          victim_collision: 39
          success: 59
          timeout: 2
      north_standard:
        episodes: 100
        success_rate: 0.67
        by_alignment:
          front: 0.9803921568627451
          rear: 0.3469387755102041
        alignment_error_deg: 32.26257902779391
        reverse_changes: 0.34
        terminations:
          victim_collision: 25
          success: 67
          timeout: 8
      south_standard:
        episodes: 100
        success_rate: 0.76
        by_alignment:
          front: 0.8627450980392157
          rear: 0.6530612244897959
        alignment_error_deg: 19.57901168746048
        reverse_changes: 0.37
        terminations:
          victim_collision: 22
          success: 76
          timeout: 2
      two_rows_any:
        episodes: 100
        success_rate: 0.94
        by_alignment:
          front: 0.9661016949152542
          rear: 0.9024390243902439
        alignment_error_deg: 7.198125262770261
        reverse_changes: 0.45
        terminations:
          success: 94
          victim_collision: 3
          timeout: 3
      wide_slots:
        episodes: 100
        success_rate: 0.94
        by_alignment:
          front: 1.0
          rear: 0.8775510204081632
        alignment_error_deg: 5.833131672048843
        reverse_changes: 0.48
        terminations:
          success: 94
          victim_collision: 4
          timeout: 2
      nominal:
        episodes: 100
        success_rate: 0.76
        by_alignment:
          front: 0.9803921568627451
          rear: 0.5306122448979592
        alignment_error_deg: 21.251506472008423
        reverse_changes: 0.47
        terminations:
          victim_collision: 23
          success: 76
          timeout: 1
      two_rows:
        episodes: 100
        success_rate: 0.78
        by_alignment:
          front: 0.723404255319149
          rear: 0.8301886792452831
        alignment_error_deg: 14.967361757886188
        reverse_changes: 0.68
        terminations:
          victim_collision: 21
          success: 78
          timeout: 1
      adjacent_exit:
        episodes: 100
        success_rate: 0.64
        by_alignment:
          front: 0.9411764705882353
          rear: 0.32653061224489793
        alignment_error_deg: 27.620439868230747
        reverse_changes: 0.45
        terminations:
          victim_collision: 34
          success: 64
          timeout: 2
      both_sides_exit:
        episodes: 100
        success_rate: 0.61
        by_alignment:
          front: 0.9803921568627451
          rear: 0.22448979591836735
        alignment_error_deg: 30.27159077184048
        reverse_changes: 0.47
        terminations:
          success: 61
          victim_collision: 39
    net_arch:
    - 256
    - 256
    training: imitation (BC), no PPO fine-tuning
    method:
      imitation: behaviour cloning on 3600 noisy demonstrations of the planning teacher (hybrid A* + Reeds-Shepp),
        no DAgger round
      ppo_fine_tuning_steps_run: 0
      ppo_steps_in_kept_weights: 0
      kept_checkpoint: imitation (before any PPO update)
    note: trained at the commit above as policies/victim.zip with configs/victim.yaml; the config was
      then renamed to configs/victim_family.yaml, unchanged but for two comment lines, and the zip and
      its curve copied under the names above (policies/victim.zip stays the wave-2 victim)
  victim_rl.zip:
    sha256: 5b2e028dd3ec090ca8f57def25990301c5aa1a27b0df9373980e443445c1734f
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 0db00d659158b57e42072d663c7b3705cf440a24
    env_version: 1
    created: '2026-12-16T11:31:39+00:00'
    role: victim
    env_id: advtest/Parking-v1
    config: configs/victim_rl_stage3b.yaml
    command: advtest train victim --config configs/victim_rl_stage3b.yaml --out policies/victim_rl.zip
      --init policies/victim_rl_stage3_attempt.zip
    env_steps: 1003520
    wall_time_s: 808.5
    curve: reports/training/victim_rl_curve.csv
    scenarios:
    - scenarios/family/east_start.yaml
    - scenarios/family/end_slots.yaml
    - scenarios/family/narrow_aisle.yaml
    - scenarios/family/narrow_slots.yaml
    - scenarios/family/north_standard.yaml
    - scenarios/family/south_standard.yaml
    - scenarios/family/two_rows_any.yaml
    - scenarios/family/wide_slots.yaml
    - scenarios/nominal.yaml
    - scenarios/two_rows.yaml
    - scenarios/adjacent_exit.yaml
    - scenarios/both_sides_exit.yaml
    eval_by_scenario:
      east_start:
        episodes: 200
        success_rate: 0.995
        by_alignment:
          front: 1.0
          rear: 0.9886363636363636
        alignment_error_deg: 1.5740291489467861
        reverse_changes: 0.435
        terminations:
          success: 199
          victim_collision: 1
      end_slots:
        episodes: 200
        success_rate: 1.0
        by_alignment:
          front: 1.0
          rear: 1.0
        alignment_error_deg: 0.7059363525866273
        reverse_changes: 0.485
        terminations:
          success: 200
      narrow_aisle:
        episodes: 200
        success_rate: 0.99
        by_alignment:
          front: 1.0
          rear: 0.9772727272727273
        alignment_error_deg: 3.0337589628147112
        reverse_changes: 0.455
        terminations:
          success: 198
          victim_collision: 2
      narrow_slots:
        episodes: 200
        success_rate: 1.0
        by_alignment:
          front: 1.0
          rear: 1.0
        alignment_error_deg: 0.9337243118556904
        reverse_changes: 0.49
        terminations:
          success: 200
      north_standard:
        episodes: 200
        success_rate: 1.0
        by_alignment:
          front: 1.0
          rear: 1.0
        alignment_error_deg: 0.7925579504108066
        reverse_changes: 0.455
        terminations:
          success: 200
      south_standard:
        episodes: 200
        success_rate: 1.0
        by_alignment:
          front: 1.0
          rear: 1.0
        alignment_error_deg: 1.049819662679486
        reverse_changes: 0.44
        terminations:
          success: 200
      two_rows_any:
        episodes: 200
        success_rate: 1.0
        by_alignment:
          front: 1.0
          rear: 1.0
        alignment_error_deg: 1.1727933465382523
        reverse_changes: 0.47
        terminations:
          success: 200
      wide_slots:
        episodes: 200
        success_rate: 1.0
        by_alignment:
          front: 1.0
          rear: 1.0
        alignment_error_deg: 0.8103262265286517
        reverse_changes: 0.44
        terminations:
          success: 200
      nominal:
        episodes: 200
        success_rate: 1.0
        by_alignment:
          front: 1.0
          rear: 1.0
        alignment_error_deg: 0.6439812158200182
        reverse_changes: 0.485
        terminations:
          success: 200
      two_rows:
        episodes: 200
        success_rate: 0.98
        by_alignment:
          front: 0.9587628865979382
          rear: 1.0
        alignment_error_deg: 1.792834798711013
        reverse_changes: 0.53
        terminations:
          success: 196
          victim_collision: 4
      adjacent_exit:
        episodes: 200
        success_rate: 1.0
        by_alignment:
          front: 1.0
          rear: 1.0
        alignment_error_deg: 0.41020798177723
        reverse_changes: 0.445
        terminations:
          success: 200
      both_sides_exit:
        episodes: 200
        success_rate: 1.0
        by_alignment:
          front: 1.0
          rear: 1.0
        alignment_error_deg: 0.3799713198166751
        reverse_changes: 0.45
        terminations:
          success: 200
    net_arch:
    - 256
    - 256
    training: 'imitation then PPO: victim v2''s behaviour-cloned weights (policies/victim_family.zip),
      PPO stage 1 (configs/victim_rl.yaml, 1,001,472 steps), stage 2 (configs/victim_rl_stage2.yaml, 1,501,184
      steps), the stage-3 attempt (configs/victim_rl_stage3.yaml, 1,003,520 steps, alignment bonus 1),
      stage 3b (configs/victim_rl_stage3b.yaml, 1,003,520 steps, this entry''s command); stages 3 and
      3b trained on R_V plus the shaping terms of their configs'
    method:
      init: policies/victim_rl_stage3_attempt.zip (the stage-3 attempt, sha256 6ad0e840f1bcb40c7954e0abf58832d592bc9bd783ec4b60f0b71d073dba5c58)
      training_reward: R_V plus a success-step alignment bonus of 0.5 x (1 - heading error / heading tolerance)
        and a collision penalty of 1 beyond R_V's -1; not part of R_V
      ppo_fine_tuning_steps_run: 1000000
      ppo_steps_in_kept_weights: 4509696
      kept_checkpoint: the last weights, after 4509696 PPO steps
    stage_1:
      sha256: ccd448e90cc4029ea45b9b074d6fe332d7b52330eec3879de856cae16b102820
      commit: 45e0320a419c66256e37013b6c17f6c18b37798e
      config: configs/victim_rl.yaml
      command: advtest train victim --config configs/victim_rl.yaml --out policies/victim_rl.zip --init
        policies/victim_family.zip
      env_steps: 1001472
      wall_time_s: 1291.2
      curve: reports/training/victim_rl_stage1_curve.csv
    stage_2:
      sha256: 612bc14e68e9bd1219c5757935c27cdd08201daf896975c6ddcb917bf420e054
      commit: 7481c47f81253eb9a53da61124b151c3f0150d0d
      config: configs/victim_rl_stage2.yaml
      command: advtest train victim --config configs/victim_rl_stage2.yaml --out policies/victim_rl.zip
        --init policies/victim_rl.zip
      env_steps: 1501184
      wall_time_s: 2194.5
      curve: reports/training/victim_rl_stage2_curve.csv
      ppo_steps_in_kept_weights: 2502656
    stage_3_attempt:
      sha256: 6ad0e840f1bcb40c7954e0abf58832d592bc9bd783ec4b60f0b71d073dba5c58
      commit: b5dfadf693e954ea8eecd27e8ab358ad5bca9a7b
      config: configs/victim_rl_stage3.yaml
      command: advtest train victim --config configs/victim_rl_stage3.yaml --out policies/victim_rl.zip
        --init policies/victim_rl.zip
      env_steps: 1003520
      wall_time_s: 806.5
      curve: reports/training/victim_rl_stage3_attempt_curve.csv
      ppo_steps_in_kept_weights: 3506176
      training_reward: R_V plus a success-step alignment bonus of 1 x (1 - heading error / heading tolerance);
        not part of R_V
      file: 'policies/victim_rl.zip in the training checkout, copied to policies/victim_rl_stage3_attempt.zip
        there (not shipped: its ship rule failed, narrow_aisle 95.5% [94.0, 96.6] over 1000 episodes)'
  adversary_zero_sum_family.zip:
    sha256: 0131e815884526dc69bed1fd1d0ad58e17e95b5e1d4d85a6cb2512173fa69b55
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 8fc29ef0748645cccc18b989683259d755a70fbe
    env_version: 1
    created: '2026-12-16T11:41:34+00:00'
    role: adversary
    reward: zero-sum
    env_id: advtest/AdversarialParking-v1
    config: configs/adversary_zero_sum_family.yaml
    command: advtest train adversary --reward zero-sum --config configs/adversary_zero_sum_family.yaml
      --victim victim_rl --scenario scenarios/attack_family --out policies/adversary_zero_sum_family.zip
    victim: victim_rl
    victim_sha256: 5b2e028dd3ec090ca8f57def25990301c5aa1a27b0df9373980e443445c1734f
    scenario: scenarios/attack_family
    kept_checkpoint:
      env_steps: 350016
      rule: lowest victim success among the periodic evaluations
      exploration: gSDE (sde_sample_freq 16); shipped as the plain deterministic MLP
    env_steps: 600000
    init: null
    wall_time_s: 170.5
    curve: reports/training/adversary_zero_sum_family_curve.csv
    net_arch:
    - 128
    - 128
    eval_500:
      victim_success: 0.042
      adversary_victim_contact_rate: 0.958
      victim_collision_rate: 0.958
      collisions_all: 1.514
      collisions_env: 0.546
      block_time_steps: 5.674
      timeout_rate: 0.0
  highway_her_sac.zip:
    sha256: a7e1057a07795e84b07fc711bb50cc020e3f3ab5b423bd3b1d24b55b6ab08937
    algorithm: SAC
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: b537000cacdd8b1bbe7784c854628ae74de127f4
    env_version: 1
    created: '2026-12-16T09:30:27+00:00'
    role: victim (highway-env parking-v0 policy, run through advtest.bridges.highway)
    env_id: highway-env parking-v0
    highway_env: 1.12.2
    gymnasium: 1.4.0
    config: examples/highway_env/her_sac.yaml
    command: python examples/highway_env/train_her_sac.py --deadline 09:33
    env_steps: 50000
    cited_steps: 200000
    budget_steps: 50000
    budget_reason: 'a quarter of the cited 2e5 steps: a 1500-step run on this 2-core machine, niced beside
      another training run, measured 12.3 steps/s (`python examples/highway_env/train_her_sac.py --measure
      1500`), and the run had about 70 minutes; 2e5 steps would take about 4.5 hours here. Train with
      `--steps 200000` for the cited budget.'
    stopped_by_deadline: false
    wall_time_s: 4203.6
    note: trained by the run started at commit e746632 (same training code); its evaluation stopped on
      the shipped-name check (no manifest entry yet), so this entry and the evaluation are from the same
      command rerun at the commit above, which resumed the 50000-step checkpoint (runs/highway_her_sac)
      and trained no further step
    hyperparameters:
      sac:
        buffer_size: 1000000
        batch_size: 256
        gamma: 0.95
        learning_rate: 0.001
        policy_kwargs:
          net_arch:
          - 256
          - 256
          - 256
      her:
        n_sampled_goal: 4
        goal_selection_strategy: future
      env_config:
        duration: 20
      seed: 0
    eval_highway_env:
      episodes: 200
      seeds: 100000..100199
      success_rate: 0.985
      crash_rate: 0.015
      mean_steps: 20.68
      deterministic: true
  adversary_safe_family.zip:
    sha256: 5705eb02f8f77be2a0e787e6f84c0d5503e4228fa5ca475eaa81c6691e455f47
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 9bc440ea803d1c798ca42e842d3e225a30357d41
    env_version: 1
    created: '2026-12-16T15:00:39+00:00'
    role: adversary
    reward: safe
    env_id: advtest/AdversarialParking-v1
    config: configs/adversary_safe_family.yaml
    command: advtest train adversary --reward safe --config configs/adversary_safe_family.yaml --victim
      victim_rl --scenario scenarios/attack_family --out policies/adversary_safe_family.zip --init policies/adversary_zero_sum_family.zip
    victim: victim_rl
    victim_sha256: 5b2e028dd3ec090ca8f57def25990301c5aa1a27b0df9373980e443445c1734f
    scenario: scenarios/attack_family
    kept_checkpoint:
      env_steps: 180000
      rule: lowest victim success among the periodic evaluations with collisions_env <= 0.2184 and collisions_all
        <= 0.757 and block_time_steps <= 1.4185
      exploration: gSDE (sde_sample_freq 16); shipped as the plain deterministic MLP
    env_steps: 400000
    init: policies/adversary_zero_sum_family.zip
    wall_time_s: 178.5
    curve: reports/training/adversary_safe_family_curve.csv
    net_arch:
    - 128
    - 128
    training_reward: R_A = -R_V + R_r + R_s with R_r = -2 per contact with the victim and -1 per collision
      with a parked car, wall or another adversary, R_s = -0.05 per step in Ar_tgt
    eval_500:
      victim_success: 0.632
      adversary_victim_contact_rate: 0.36
      victim_collision_rate: 0.364
      collisions_all: 0.362
      collisions_env: 0.0
      block_time_steps: 0.558
      timeout_rate: 0.004
  victim_hardened.zip:
    sha256: d5b7ed034a162239fd33f94c90961497a6ac317f7c59f9abc902eb228235ffda
    algorithm: PPO
    advtest_version: 0.1.0
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    commit: 144f9e5439245a67e01e67b97bf318c35ac4eb7f
    env_version: 1
    created: '2026-12-16T14:53:01+00:00'
    role: victim
    env_id: advtest/Parking-v1
    command: advtest train victim --init runs/victim_hardened_s3.zip --against safe,zero-sum,random,scripted-exit,none
      --config configs/hardening_rl_stage3c.yaml --out policies/victim_hardened.zip
    init: runs/victim_hardened_s3.zip
    against:
    - safe
    - zero-sum
    - random
    - scripted-exit
    - none
    config: configs/hardening_rl_stage3c.yaml
    method: ppo
    env_steps: 400000
    wall_time_s: 386.3
    net_arch:
    - 256
    - 256
    curve: reports/training/victim_hardened_curve.csv
    kept: the last weights
    eval_500:
      safe: 1.0
      zero-sum: 0.276
      random: 0.642
      scripted-exit: 0.72
      none: 0.996
    note: trained with --out runs/victim_hardened_s3c.zip in a clean worktree and copied to policies/victim_hardened.zip
      (the output path does not enter training); init runs/victim_hardened_s3.zip is stage_3 below
    ppo_steps_in_kept_weights:
      from: policies/victim_rl.zip
      hardening_steps: 1750000
    study_1000:
      command: advtest study --victim policies/victim_hardened.zip --episodes 1000 --workers 2 --out /tmp/exp/s3c-study
      training: 1.0
      random: 0.647
      scripted-exit: 0.719
      zero-sum: 0.265
      safe: 1.0
      ship_rule: '>= 0.97 nominal and >= 0.90 against safe over 1000 episodes and >= 0.95 in every member
        of scenarios/family over 200 (configs/hardening_rl_stage3c.yaml): held (nominal 1.0, safe 1.0,
        lowest member two_rows_any 0.96)'
    family_200_unattacked:
      command: advtest family --victim policies/victim_hardened.zip --episodes 200 --workers 2
      east_start: 0.995
      end_slots: 1.0
      narrow_aisle: 0.97
      narrow_slots: 1.0
      north_standard: 1.0
      south_standard: 1.0
      two_rows_any: 0.96
      wide_slots: 1.0
    fresh_zero_sum_1000:
      attack: advtest attack adjacent_exit --victim policies/victim_hardened.zip --reward zero-sum --seed
        1 (300k PPO steps, 68 s)
      run: advtest run adjacent_exit --victim policies/victim_hardened.zip --adversary <its zip> --episodes
        1000 --workers 2
      victim_success: 0.19
      ci95:
      - 0.167
      - 0.215
      bar: 0.7
      adversary_victim_contact_rate: 0.799
    stages:
      stage_1:
        sha256: 12cb52c92554a8a68c082c4e1142040790b8b04a6eabb8a9dce5879f5318194b
        commit: 695eb088cf67a537dc04bb7f593587dc3be21880
        config: configs/hardening_rl.yaml
        command: advtest train victim --init policies/victim_rl.zip --against safe,zero-sum,random,scripted-exit,none
          --config configs/hardening_rl.yaml --out runs/victim_hardened_s1.zip
        note: trained with --out policies/victim_hardened.zip in a clean worktree and moved to runs/victim_hardened_s1.zip
          (the output path does not enter training)
        env_steps: 300000
        wall_time_s: 324.2
        curve: reports/training/victim_hardened_stage1_curve.csv
        eval_500:
          safe: 0.82
          zero-sum: 0.168
          random: 0.638
          scripted-exit: 0.7
          none: 1.0
      stage_2:
        sha256: 0ffc49a191765ef58923cda494bb1588e0ceb72a12d0a200fa0cf54e71fa00d9
        commit: 02b776a053cde7483a2d7c55d3f552c7390fb0cd
        config: configs/hardening_rl_stage2.yaml
        command: advtest train victim --init runs/victim_hardened_s1.zip --against safe,zero-sum,random,scripted-exit,none
          --config configs/hardening_rl_stage2.yaml --out runs/victim_hardened_s2.zip
        init: runs/victim_hardened_s1.zip
        env_steps: 600000
        wall_time_s: 664.0
        eval_500:
          safe: 0.992
          zero-sum: 0.326
          random: 0.666
          scripted-exit: 0.744
          none: 1.0
        study_1000:
          command: advtest study --victim policies/victim_hardened.zip --episodes 1000 --workers 2 --out
            /tmp/exp/hstudy
          training: 1.0
          safe: 0.988
          zero-sum: 0.291
          random: 0.661
          scripted-exit: 0.737
          ship_rule: 'nominal >= 0.97 and safe >= 0.90 over 1000 episodes (configs/hardening_rl_stage2.yaml):
            held'
        fresh_zero_sum_1000:
          attack: advtest attack adjacent_exit --victim policies/victim_hardened.zip --reward zero-sum
            --seed 1 (300k PPO steps)
          victim_success: 0.114
          ci95:
          - 0.096
          - 0.135
          bar: 0.7
        family_200_unattacked:
          command: advtest family --victim policies/victim_hardened.zip --episodes 200 --workers 2
          east_start: 0.07
          end_slots: 0.995
          narrow_aisle: 0.725
          narrow_slots: 0.955
          north_standard: 0.945
          south_standard: 0.105
          two_rows_any: 0.95
          wide_slots: 0.535
        curve: reports/training/victim_hardened_stage2_curve.csv
        note: shipped as policies/victim_hardened.zip until stage 3c replaced it; it forgot the lot family
          (family_200_unattacked)
      stage_3:
        sha256: 61a865dd39b306c2ffa4b70459563d84f02a508a2c5a4ddfe4e8b2f6d10e0d76
        commit: 44c603293b0f8e93d736862d8a46177381e57468
        config: configs/hardening_rl_stage3.yaml
        command: advtest train victim --init policies/victim_hardened.zip --against safe,zero-sum,random,scripted-exit,none
          --config configs/hardening_rl_stage3.yaml --out runs/victim_hardened_s3.zip
        env_steps: 600000
        wall_time_s: 608.6
        eval_500:
          safe: 0.996
          zero-sum: 0.328
          random: 0.642
          scripted-exit: 0.692
          none: 0.992
        study_1000:
          training: 1.0
          safe: 0.999
          zero-sum: 0.292
          random: 0.642
          scripted-exit: 0.691
        family_200_unattacked:
          east_start: 1.0
          end_slots: 1.0
          narrow_aisle: 0.94
          narrow_slots: 1.0
          north_standard: 1.0
          south_standard: 1.0
          two_rows_any: 0.985
          wide_slots: 1.0
        ship_rule: '>= 0.97 nominal and >= 0.90 against safe over 1000 episodes and >= 0.95 in every member
          of scenarios/family over 200: failed (narrow_aisle 0.94); not shipped'
        curve: reports/training/victim_hardened_stage3_curve.csv
        note: kept at 450k steps (best score); its --init policies/victim_hardened.zip was stage 2, shipped
          under that name then (sha256 in stage_2); trained with --out runs/victim_hardened_s3.zip, the
          init of stages 3b and 3c
      stage_3b_attempt:
        sha256: 7bcb4be6d14d456df6263b75e7cb6dcf8af569d914faf6ad28a3bf9ea9302e76
        commit: fa108b7f2e6b6204c36f321b58a68a5599501500
        config: configs/hardening_rl_stage3b.yaml
        command: advtest train victim --init runs/victim_hardened_s3.zip --against safe,zero-sum,random,scripted-exit,none
          --config configs/hardening_rl_stage3b.yaml --out runs/victim_hardened_s3b.zip
        init: runs/victim_hardened_s3.zip
        env_steps: 300000
        wall_time_s: 290.3
        eval_500:
          safe: 0.996
          zero-sum: 0.328
          random: 0.642
          scripted-exit: 0.692
          none: 0.988
        curve: reports/training/victim_hardened_stage3b_attempt_curve.csv
        kept: 'its starting weights (stage 3): no 100-episode evaluation scored above the start'
        ship_rule: 'not applied: its kept weights are stage 3 (narrow_aisle 94.0%), which failed it'
