# RL Baselines3 Zoo hyperparameters for PPO on the chute-env levels (the file `python -m rl_zoo3.train --algo ppo
# --env chute_env/Landing-v0 --gym-packages chute_env --conf-file configs/rl_zoo/ppo.yml` reads).
# They follow configs/train/landing_ppo.yaml, the config of the shipped policy: PPO with a 128x128 tanh MLP,
# VecNormalize, long rollouts (a drop lasts ~180 decisions of 1 s) and the heading-frame observation (the riser
# drives are fixed in the body frame, so the policy need not learn the rotation by yaw). RL Zoo steps Gymnasium
# envs in a DummyVecEnv (8 here); `chute train` with the native batched env is ~10x faster per step.
chute_env/LandingCalm-v0: &landing
  env_wrapper: chute_env.envs.wrappers.HeadingFrameObservation
  normalize: "dict(norm_obs=True, norm_reward=True, gamma=0.995)"
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[128, 128], activation_fn=nn.Tanh)"
  n_steps: 1024
  batch_size: 1024
  n_epochs: 5
  learning_rate: !!float 3e-4
  gamma: 0.995
  gae_lambda: 0.95
  ent_coef: 0.005
  clip_range: 0.2
chute_env/Landing-v0:
  <<: *landing
  n_timesteps: !!float 4e6
chute_env/LandingGusty-v0:
  <<: *landing
  n_timesteps: !!float 4e6
chute_env/Aircraft-v0:
  <<: *landing
  n_timesteps: !!float 4e6
# The v1 levels (the wind estimate in the observations): the same settings.
chute_env/LandingCalm-v1:
  <<: *landing
chute_env/Landing-v1:
  <<: *landing
  n_timesteps: !!float 6e6
chute_env/LandingGusty-v1:
  <<: *landing
  n_timesteps: !!float 6e6
