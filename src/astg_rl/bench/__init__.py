"""The benchmark entry points, beside the console commands of :mod:`astg_rl.cli` (nothing imports them):

| command | module |
|---|---|
| ``astg-bench-env`` | :mod:`astg_rl.bench.env`: env steps per second |
| ``astg-bench-models`` | :mod:`astg_rl.bench.models`: lookahead and update cost per model |
| ``astg-bench-deploy`` | :mod:`astg_rl.bench.deploy`: one decision, eager against the exported file on ONNX Runtime |
| ``astg-bench-train`` | :mod:`astg_rl.bench.train`: the real trainer, the full protocol extrapolated |

Speed and memory figures live here, never in timed tests; docs/performance.md quotes them with the
command that produced each.
"""
