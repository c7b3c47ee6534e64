# The deterministic policy on the env's true reward every `interval` env frames (env.eval_interval by default).
interval: ${env.eval_interval}
episodes: 5
