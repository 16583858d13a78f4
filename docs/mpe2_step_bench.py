import time
from mpe2 import simple_spread_v3
env = simple_spread_v3.parallel_env(N=3, local_ratio=0.5, max_cycles=25, continuous_actions=False)
obs, _ = env.reset(seed=0)
t = 0
n = 20000
start = time.perf_counter()
for _ in range(n):
    t += 1
    actions = {a: ((t + i) // 3) % 5 for i, a in enumerate(env.agents)}
    obs, r, term, trunc, _ = env.step(actions)
    if not env.agents:
        env.reset()
el = time.perf_counter() - start
print(f"mpe2 parallel_env simple_spread_v3 step: {el / n * 1e9:.0f} ns ({n / el:.0f} steps/s)")
