"""Training: victim (BC + DAgger + PPO), adversaries (PPO), hardening; manifest entries."""
