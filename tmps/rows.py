"""A time series kept compact: rows of numbers appended one by one into a float64 array that
doubles as it fills, so that a probe sampling 100 times a second for an hour holds 8 bytes per
value (a tuple of Python floats holds about 30 and more), and a long run's memory stays flat.
"""
import numpy as np


class Rows:
    """Rows of ``width`` numbers (fixed by the first row appended). Iterating gives tuples of
    Python floats, as a list of tuples would; ``array()`` gives the (n, width) array."""

    def __init__(self):
        self._data, self._n = None, 0

    def append(self, row) -> None:
        values = np.asarray(row, np.float64)
        if self._data is None:
            self._data = np.empty((64, len(values)), np.float64)
        elif self._n == len(self._data):
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
        self._data[self._n] = values
        self._n += 1

    def array(self) -> np.ndarray:
        return self._data[:self._n] if self._data is not None else np.empty((0, 0))

    def column(self, k: int) -> np.ndarray:
        return self.array()[:, k]

    def __len__(self) -> int:
        return self._n

    def __bool__(self) -> bool:
        return self._n > 0

    def __iter__(self):
        return (tuple(row) for row in self.array().tolist())

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [tuple(row) for row in self.array()[k].tolist()]
        return tuple(self.array()[k].tolist())

    def __getstate__(self):
        return {"rows": self.array().copy()}

    def __setstate__(self, state):
        rows = state["rows"]
        self._data, self._n = (rows.copy(), len(rows)) if rows.size else (None, 0)
