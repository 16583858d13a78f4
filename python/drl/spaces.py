"""drl's spaces as Gymnasium spaces, and back.

The Rust side describes a space as a dict: ``{"kind": "discrete", "n"}``,
``{"kind": "box", "low", "high", "shape"}`` (float32) or
``{"kind": "multi_discrete", "nvec"}``.
"""

import numpy as np
from gymnasium import spaces


def from_dict(d, seed=None):
    """The Gymnasium space of a drl space dict."""
    kind = d["kind"]
    if kind == "discrete":
        return spaces.Discrete(int(d["n"]), seed=seed)
    if kind == "box":
        shape = tuple(int(s) for s in d["shape"])
        low = np.asarray(d["low"], dtype=np.float32).reshape(shape)
        high = np.asarray(d["high"], dtype=np.float32).reshape(shape)
        return spaces.Box(low=low, high=high, shape=shape, dtype=np.float32, seed=seed)
    if kind == "multi_discrete":
        return spaces.MultiDiscrete(np.asarray(d["nvec"], dtype=np.int64), seed=seed)
    raise ValueError(f"unknown space kind {kind!r}")


def to_dict(space):
    """The drl space dict of a Gymnasium space (Discrete starting at 0, Box,
    MultiDiscrete); anything else is a ValueError naming it."""
    if isinstance(space, spaces.Discrete):
        if int(space.start) != 0:
            raise ValueError(f"drl's Discrete spaces start at 0, not {space.start}")
        return {"kind": "discrete", "n": int(space.n)}
    if isinstance(space, spaces.Box):
        low = np.broadcast_to(space.low, space.shape).astype(np.float32)
        high = np.broadcast_to(space.high, space.shape).astype(np.float32)
        return {
            "kind": "box",
            "low": low.ravel().tolist(),
            "high": high.ravel().tolist(),
            "shape": list(space.shape),
        }
    if isinstance(space, spaces.MultiDiscrete):
        return {"kind": "multi_discrete", "nvec": [int(n) for n in np.ravel(space.nvec)]}
    raise ValueError(f"drl cannot train on a {type(space).__name__} space")
