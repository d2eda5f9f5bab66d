import numpy as np

import flutterlab

ARRAYS = flutterlab.Run._ARRAYS


def bits(a):
    a = np.ascontiguousarray(a)
    return a.view(np.uint64) if a.dtype == np.float64 else a


def assert_same_run(a, b):
    """Every column of two runs equal bit for bit, same events."""
    for k in ARRAYS:
        x, y = getattr(a, k), getattr(b, k)
        assert x.shape == y.shape, k
        assert x.dtype == y.dtype, k
        assert np.array_equal(bits(x), bits(y)), f"column {k} differs"
    ev = lambda r: [(e["step"], e["kind"], e["text"]) for e in r.events if e["kind"] != "abort"]
    assert ev(a) == ev(b)


def summary_without_path(s):
    s = dict(s)
    s.pop("recording", None)
    return s
