# PPO on RLlib (the [rllib] extra) on Landing-v0, the benchmark's level, through the native batched env: the RLlib
# run whose benchmark figures stand beside the shipped SB3 policy's (README, docs/training.md). Same held-out seeds
# and episode count as landing_ppo; the heading frame and entropy bonus of rllib_ppo.
name: rllib_landing
backend: rllib
env_id: chute_env/Landing-v0
algo: PPO
policy_kwargs: {net_arch: [128, 128]}
n_envs: 16
normalize: {enabled: false}
observation_frame: heading
total_timesteps: 1200000
hyperparams: {n_steps: 512, batch_size: 512, n_epochs: 6, learning_rate: 0.0003, gamma: 0.995, ent_coef: 0.01}
eval: {freq_steps: 300000, seed: 900000, episodes: 60}
seed: 0
