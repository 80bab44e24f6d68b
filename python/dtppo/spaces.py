"""Box descriptions of the observation and action spaces (gymnasium is not a dependency).

``Box`` has the fields of ``gymnasium.spaces.Box`` that describe it (``low``, ``high``, ``shape``,
``dtype``), plus ``sample`` and ``contains``; ``gymnasium.spaces.Box(b.low, b.high, b.shape, b.dtype)``
turns it into one.
"""

import numpy as np


class Box:
    def __init__(self, low, high, shape, dtype=np.float64):
        self.shape = tuple(int(s) for s in shape)
        self.dtype = np.dtype(dtype)
        self.low = np.full(self.shape, low, dtype=self.dtype)
        self.high = np.full(self.shape, high, dtype=self.dtype)

    def sample(self, rng=None):
        """A uniform draw (bounded boxes only)."""
        rng = np.random.default_rng() if rng is None else rng
        if not (np.all(np.isfinite(self.low)) and np.all(np.isfinite(self.high))):
            raise ValueError("sample() needs a bounded box")
        return rng.uniform(self.low, self.high).astype(self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

    def __repr__(self):
        lo, hi = self.low.flat[0], self.high.flat[0]
        return f"Box({lo}, {hi}, {self.shape}, {self.dtype})"

    def __eq__(self, other):
        return (isinstance(other, Box) and self.shape == other.shape and self.dtype == other.dtype
                and np.array_equal(self.low, other.low) and np.array_equal(self.high, other.high))
