"""What serves only the studies (the notebooks beyond the paper's eight): searched gaits
(``command_noise``, ``push_search``, ``spread_push``), learning runs and their
variants (``learning_runs``, ``levers``; learning at F = 1 and through flips,
``tigrillo_lib.closed_learning`` and ``tigrillo_lib.flip_learning``, are the core's: notebook
05's best protocol learns with them), replays
(``replay``, ``replay_cache``, ``replay_verdict``) and the phase analysis (``phase_wander``,
``waveform``). The paper's core (``tigrillo_lib``) never imports this package."""
