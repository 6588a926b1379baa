"""bench.perf.timing: interleaved runs (round by round, a hook before each timed call)."""

from isobench.bench.perf.timing import best_of_interleaved, interleaved


def test_calls_are_interleaved_round_by_round_after_the_warmup_and_the_hook():
    calls = []
    fns = {"a": lambda: calls.append("a") or "ra", "b": lambda: calls.append("b") or "rb"}
    seconds, last = interleaved(fns, 3, warmup=1, before_each=lambda: calls.append("-"))
    assert calls == ["a", "b"] + ["-", "a", "-", "b"] * 3      # warm-up: no hook
    assert [len(s) for s in seconds.values()] == [3, 3]
    assert all(t >= 0.0 for s in seconds.values() for t in s)
    assert last == {}                                           # results dropped by default
    _, last = interleaved(fns, 1, keep=True)
    assert last == {"a": "ra", "b": "rb"}


def test_best_of_interleaved_is_the_least_of_the_samples():
    import time
    # the least pause of each lies 20-30 ms below its next one (room for a late wake-up)
    pauses = {"short": iter([0.06, 0.01, 0.03]), "long": iter([0.16, 0.10, 0.13])}
    fns = {name: (lambda it=it: time.sleep(next(it))) for name, it in pauses.items()}
    best = best_of_interleaved(fns, repeat=3, warmup=0)
    assert 0.01 <= best["short"] < 0.03 and 0.10 <= best["long"] < 0.13
    assert best_of_interleaved(fns, repeat=0, warmup=0) == {"short": float("inf"),
                                                           "long": float("inf")}
