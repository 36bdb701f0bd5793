# PPO on RLlib (the [rllib] extra) on LandingCalm-v0 through the native batched env: the RLlib backend's short run.
# Evaluated like the SB3 runs (CEP50 on the held-out seeds); the best module is saved as rllib_module/ and loads as
# the `rllib` controller (`chute eval` with `controller: rllib, kwargs: {path: RUN_DIR}` and --trust).
name: rllib_ppo
backend: rllib
env_id: chute_env/LandingCalm-v0
algo: PPO
policy_kwargs: {net_arch: [64, 64]}
n_envs: 8
normalize: {enabled: false}
observation_frame: heading
total_timesteps: 1200000
hyperparams: {n_steps: 512, batch_size: 256, n_epochs: 6, learning_rate: 0.0003, gamma: 0.995, ent_coef: 0.01}
eval: {freq_steps: 200000, seed: 900000, episodes: 20}
seed: 0
