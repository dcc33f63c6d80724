"""What serves only the studies (the notebooks beyond the paper's eight): searched gaits
(``command_noise``, ``push_search``, ``spread_push``), learning variants (``closed_learning``,
``flip_learning``, ``learning_runs``, ``levers``), replays
(``replay``, ``replay_cache``, ``replay_verdict``) and the phase analysis (``phase_wander``,
``waveform``). The paper's core (``tigrillo_lib``) never imports this package."""
