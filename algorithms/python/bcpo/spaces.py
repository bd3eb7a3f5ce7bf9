"""Spaces with Gymnasium 1.x's documented interface (shape, dtype, low, high, sample, contains,
seed), written for bcpo without depending on gymnasium."""
import numpy as np


class Box:
    """A box of float32 vectors, low <= x <= high per dimension (bounds may be infinite)."""

    def __init__(self, low, high, seed=None):
        self.low = np.asarray(low, dtype=np.float32).copy()
        self.high = np.asarray(high, dtype=np.float32).copy()
        if self.low.shape != self.high.shape or self.low.ndim != 1:
            raise ValueError(f"Box: low {self.low.shape} and high {self.high.shape} must be "
                             "vectors of one shape")
        if np.any(self.low > self.high):
            raise ValueError("Box: low > high somewhere")
        self.low.flags.writeable = False
        self.high.flags.writeable = False
        self.shape = self.low.shape
        self.dtype = np.dtype(np.float32)
        self._rng = np.random.default_rng(seed)

    def seed(self, seed=None):
        """Seeds sample(); returns [seed] as Gymnasium's spaces do."""
        self._rng = np.random.default_rng(seed)
        return [seed]

    def is_bounded(self, manner="both"):
        below, above = np.all(np.isfinite(self.low)), np.all(np.isfinite(self.high))
        return {"both": below and above, "below": below, "above": above}[manner]

    def sample(self):
        """Uniform where bounded, a normal where unbounded on both sides, an exponential shifted
        from the finite bound where bounded on one side (Gymnasium's rule)."""
        low, high = self.low.astype(np.float64), self.high.astype(np.float64)
        out = np.empty(self.shape, dtype=np.float64)
        both = np.isfinite(low) & np.isfinite(high)
        none = ~np.isfinite(low) & ~np.isfinite(high)
        lower = np.isfinite(low) & ~np.isfinite(high)
        upper = ~np.isfinite(low) & np.isfinite(high)
        out[both] = self._rng.uniform(low[both], high[both])
        out[none] = self._rng.normal(size=int(none.sum()))
        out[lower] = low[lower] + self._rng.exponential(size=int(lower.sum()))
        out[upper] = high[upper] - self._rng.exponential(size=int(upper.sum()))
        return np.clip(out, low, high).astype(np.float32)

    def contains(self, x):
        x = np.asarray(x)
        if x.shape != self.shape or not np.can_cast(x.dtype, self.dtype, casting="same_kind"):
            return False
        return bool(np.all(x >= self.low) and np.all(x <= self.high))

    def __contains__(self, x):
        return self.contains(x)

    def __repr__(self):
        return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, float32)"

    def __eq__(self, other):
        return (isinstance(other, Box) and np.array_equal(self.low, other.low)
                and np.array_equal(self.high, other.high))


def observation_box(low, high, context_size, visible_context, seed=None):
    """The observation space of a task, with `context_size` unbounded entries appended when the
    context is visible (normalized over its training range, it may leave [-1, 1] outside it)."""
    if visible_context:
        low = np.concatenate([low, np.full(context_size, -np.inf, np.float32)])
        high = np.concatenate([high, np.full(context_size, np.inf, np.float32)])
    return Box(low, high, seed=seed)
