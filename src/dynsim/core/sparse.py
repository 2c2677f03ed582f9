"""Matrices of backend expressions held by their nonzero entries (issue 10).

A network's mass matrix and the implicit form's E(x) are sparse: a chain of N masses has
about 3N nonzero entries out of 4N^2. `SparseRows` holds row i as {column: entry} and
reads like a dense list of rows (``E[i][j]`` is the zero expression where nothing is
stored; iterating a row yields every column), so code that needs a dense view keeps
working, while the stages that scale (state selection, the contract's symbol scans, code
generation, linearization) walk ``entries()`` or ``row.items()``, O(nonzeros).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence

import numpy as np


def nonzero(e) -> bool:
    """True unless ``e`` is the number 0 (fast on the zeros that fill a sparse matrix)."""
    return not (e.is_Number and e.is_zero)


class SparseRow(Sequence):
    """One row: the entries by column, the zero expression elsewhere (read-only)."""

    __slots__ = ("_cols", "_n", "_zero")

    def __init__(self, cols: dict, n: int, zero) -> None:
        self._cols, self._n, self._zero = cols, n, zero

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, j):
        if isinstance(j, slice):
            return [self[k] for k in range(*j.indices(self._n))]
        if j < 0:
            j += self._n
        if not 0 <= j < self._n:
            raise IndexError(j)
        return self._cols.get(j, self._zero)

    def __iter__(self) -> Iterator:
        get, zero = self._cols.get, self._zero
        return (get(j, zero) for j in range(self._n))

    def items(self) -> list[tuple[int, object]]:
        """(column, entry) of the nonzero entries, by column."""
        return sorted(self._cols.items())

    def columns(self) -> list[int]:
        return sorted(self._cols)


class SparseRows(Sequence):
    """An n x m matrix of backend expressions by rows of nonzero entries (read-only)."""

    __slots__ = ("_rows", "ncols", "zero")

    def __init__(self, rows: Iterable[dict], ncols: int, zero) -> None:
        self._rows = [SparseRow({j: e for j, e in r.items() if nonzero(e)}, ncols, zero)
                      for r in rows]
        self.ncols, self.zero = ncols, zero

    @classmethod
    def from_dense(cls, rows: Sequence[Sequence], zero) -> SparseRows:
        """From a dense list of rows (the zero entries are not kept)."""
        if isinstance(rows, SparseRows):
            return rows
        n = len(rows[0]) if len(rows) else 0
        return cls(({j: e for j, e in enumerate(r) if nonzero(e)} for r in rows), n, zero)

    @classmethod
    def identity(cls, n: int, one, zero) -> SparseRows:
        return cls(({i: one} for i in range(n)), n, zero)

    def __len__(self) -> int:
        return len(self._rows)

    def __getitem__(self, i):
        return self._rows[i]

    def __iter__(self) -> Iterator[SparseRow]:
        return iter(self._rows)

    def entries(self) -> Iterator[tuple[int, int, object]]:
        """(row, column, entry) of every nonzero entry, row by row."""
        for i, r in enumerate(self._rows):
            for j, e in r.items():
                yield i, j, e

    def values(self) -> Iterator:
        """The nonzero entries, in the order of `entries`."""
        for _, _, e in self.entries():
            yield e

    def scatter(self, numbers) -> np.ndarray:
        """The dense float array with ``numbers`` (one per entry, in the order of
        `entries`: the entries evaluated at a point) in the entries' places, 0 elsewhere."""
        held = [(i, j) for i, j, _ in self.entries()]
        out = np.zeros((len(self._rows), self.ncols))
        if held:
            rows, cols = zip(*held, strict=True)
            out[list(rows), list(cols)] = numbers
        return out

    def map(self, fn: Callable) -> SparseRows:
        """fn applied to every nonzero entry (an entry it makes zero is dropped)."""
        return SparseRows(({j: fn(e) for j, e in r._cols.items()} for r in self._rows),
                          self.ncols, self.zero)

    def select(self, rows: Sequence[int], cols: Sequence[int]) -> SparseRows:
        """The submatrix of the given rows and columns, in their order."""
        new = {c: k for k, c in enumerate(cols)}
        return SparseRows(({new[j]: e for j, e in self._rows[i]._cols.items() if j in new}
                           for i in rows), len(cols), self.zero)

    def dense(self) -> list[list]:
        """Every entry, as lists of rows."""
        return [list(r) for r in self._rows]
