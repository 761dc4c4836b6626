"""A small linear program held in one HiGHS model and re-solved warm after changes.

The quality solvers solve sequences of linear programs that differ only in a few
coefficients or row bounds (the friction coefficient of a bisection step, the weights of a
Dinkelbach step). Building each through :mod:`scipy.optimize` costs about a millisecond of
wrapping per call; one model through HiGHS' own bindings (:mod:`highspy`), changed in place,
re-solves from the last simplex basis in a tenth of that.
"""

from __future__ import annotations

import highspy
import numpy as np
from highspy._core import _Highs

from preshape.arrays import FloatArray
from preshape.errors import QualityError

INF = float("inf")


class LinearProgram:
    """``min cost·x`` subject to ``row_lower <= A x <= row_upper`` and
    ``col_lower <= x <= col_upper``, with in-place changes between solves.

    Parameters
    ----------
    cost : (n,) float
    matrix : (m, n) float
        Dense constraint matrix; only its non-zeros are passed to the model.
    row_lower, row_upper : (m,) float
        Row bounds (``±inf`` for none).
    col_lower, col_upper : (n,) float
        Variable bounds (``±inf`` for none).
    """

    def __init__(
        self,
        cost: FloatArray,
        matrix: FloatArray,
        row_lower: FloatArray,
        row_upper: FloatArray,
        col_lower: FloatArray,
        col_upper: FloatArray,
    ) -> None:
        rows, cols = matrix.shape
        # Column-wise sparse storage of the non-zeros.
        col_of, row_of = np.nonzero(matrix.T)
        # The bare binding class: the package's ``Highs`` wrapper installs Python
        # callbacks, which print HiGHS' banner on stdout and slow every solve.
        self._highs = _Highs()
        self._highs.setOptionValue("output_flag", False)
        # Presolve would rework the changed model on every solve and drop the warm basis.
        self._highs.setOptionValue("presolve", "off")
        self._highs.passModel(
            cols,
            rows,
            col_of.size,
            int(highspy.MatrixFormat.kColwise),
            int(highspy.ObjSense.kMinimize),
            0.0,
            np.asarray(cost, dtype=np.float64),
            np.asarray(col_lower, dtype=np.float64),
            np.asarray(col_upper, dtype=np.float64),
            np.asarray(row_lower, dtype=np.float64),
            np.asarray(row_upper, dtype=np.float64),
            np.searchsorted(col_of, np.arange(cols + 1)).astype(np.int32),
            row_of.astype(np.int32),
            matrix.T[col_of, row_of],
            np.zeros(cols, dtype=np.int32),
        )

    def set_coefficients(self, rows: np.ndarray, cols: np.ndarray, values: FloatArray) -> None:
        """Set ``A[rows[j], cols[j]] = values[j]`` for every ``j``."""
        for row, col, value in zip(rows.tolist(), cols.tolist(), values.tolist(), strict=True):
            self._highs.changeCoeff(row, col, value)

    def set_row_bounds(self, rows: np.ndarray, lower: FloatArray, upper: FloatArray) -> None:
        """Set the bounds of the given rows."""
        for row, low, high in zip(rows.tolist(), lower.tolist(), upper.tolist(), strict=True):
            self._highs.changeRowBounds(row, low, high)

    def solve(self) -> tuple[FloatArray, float] | None:
        """An optimal ``(x (n,), objective)``, or None when there is none (infeasible,
        unbounded, or the solver stopped short).

        A run that HiGHS gives up on is repeated once from scratch: a warm start can go
        numerically wrong (a feasibility program near the least μ, where the squeeze that
        balances grows without bound).

        Raises
        ------
        QualityError
            When HiGHS gives up on the program from scratch as well.
        """
        if self._highs.run() == highspy.HighsStatus.kError:
            self._highs.clearSolver()
            if self._highs.run() == highspy.HighsStatus.kError:
                raise QualityError("HiGHS failed to solve a linear program of the quality measures")
        if self._highs.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            return None
        x = np.asarray(self._highs.getSolution().col_value, dtype=np.float64)
        return x, float(self._highs.getObjectiveValue())

    def row_duals(self) -> FloatArray:
        """Dual values (m,) of the rows at the last optimal solve, in HiGHS' sign
        convention for minimisation: <= 0 on a row held at its upper bound, >= 0 at its
        lower bound."""
        return np.asarray(self._highs.getSolution().row_dual, dtype=np.float64)
