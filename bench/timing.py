"""Best-of-k wall time of a call, for the bench scripts."""

import time


def best_s(fn, repeat: int) -> float:
    """The shortest of ``repeat`` wall times of fn(), seconds."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)
