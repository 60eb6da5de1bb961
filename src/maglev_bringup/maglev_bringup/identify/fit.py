"""A bounded nonlinear least-squares fit from several starts, its Jacobian's columns evaluated in parallel.

The residual is a black box (a replay of a run, a set of runs' RMS figures), so the Jacobian is a
forward difference.  Its columns are evaluations that do not depend on one another: ``evaluate``
takes a list of parameter vectors and returns their residual vectors, and may run them anywhere
(:class:`~maglev_bringup.identify.evaluation.DaskEvaluator` runs them as Dask tasks).  A fit may also
carry *nuisance* parameters in groups whose columns touch disjoint residual rows (the initial states of a
multiple-shooting replay's windows): a group is one evaluation, with every column in it stepped at
once (Curtis, Powell and Reid's column grouping), and the Jacobian is sparse.

scipy.optimize.least_squares (trust-region reflective) does the fitting.  The standard errors are
those of the linearised problem at the optimum, ``s^2 (J^T J)^-1`` with ``s^2 = |r|^2 / (m - n)``: they
assume white residuals of one variance, which a closed loop's residuals are not, so they are a
lower bound on the uncertainty, not a confidence statement.  A parameter whose error is half its
value or more, or whose column the data leave in the null space of ``J``, is *undetermined*.
"""

from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
import scipy.sparse

#: Forward-difference step, relative to a parameter's scale.
RELATIVE_STEP = 1e-4
#: A parameter is undetermined if its standard error is at least this fraction of its size.
UNDETERMINED_FRACTION = 0.5
#: The largest Jacobian (rows x columns) solved dense (SVD, 'exact'); a larger one is sparse (LSMR).
DENSE_LIMIT = 2e7
#: What a non-finite residual (a diverged replay) is replaced with, in residual units.
DIVERGED_RESIDUAL = 1e3


@dataclass
class Bounded:
    """One fitted value: its name, start, bounds and scale (its typical size, for the step and the
    undetermined rule; the start's magnitude unless that is 0)."""

    name: str
    start: float
    low: float = -np.inf
    high: float = np.inf
    scale: float = 0.0

    def __post_init__(self):
        if not self.low <= self.start <= self.high:
            raise ValueError(f'{self.name}: start {self.start:g} is outside its bounds [{self.low:g}, {self.high:g}]')
        if self.scale <= 0.0:
            finite = [abs(b) for b in (self.low, self.high) if np.isfinite(b) and b != 0.0]
            self.scale = abs(self.start) or (max(finite) if finite else 1.0)


@dataclass
class Nuisance:
    """Nuisance parameters in groups: ``start`` (k,) values, ``groups`` a list of index arrays into
    them whose columns touch disjoint residual rows, ``rows[j]`` the residual rows column ``j`` touches,
    ``scale`` (k,) each one's size."""

    start: np.ndarray
    groups: list
    rows: list
    scale: np.ndarray


@dataclass
class FitResult:
    """The best of the starts.

    Attributes
    ----------
    values : (n,) fitted parameters; ``nuisance`` (k,) the fitted nuisance values
    standard_errors : (n,) ``inf`` where undetermined by the data (null space)
    undetermined : (n,) bool
    at_bound : list of str: ``''``, ``'low'`` or ``'high'`` per parameter
    cost : 0.5 |r|^2 at the optimum; ``residual`` the vector; ``rms`` its RMS
    starts : list of dict: each start's initial values, final values, cost, evaluations, status
    evaluations : int, in all starts
    """

    values: np.ndarray
    nuisance: np.ndarray
    standard_errors: np.ndarray
    undetermined: np.ndarray
    at_bound: list
    cost: float
    residual: np.ndarray
    rms: float
    starts: list = field(default_factory=list)
    evaluations: int = 0


def finite_residual(vector):
    """``vector`` as float64 with every non-finite entry replaced by :data:`DIVERGED_RESIDUAL`."""
    vector = np.asarray(vector, dtype=float)
    return np.where(np.isfinite(vector), vector, DIVERGED_RESIDUAL)


def start_points(parameters, count, seed=0):
    """``count`` starting vectors: the parameters' starts, then draws inside their bounds (log-uniform
    between finite positive bounds, else uniform over the start +- its scale, clipped to the bounds)."""
    rng = np.random.default_rng(seed)
    points = [np.array([p.start for p in parameters], dtype=float)]
    for _ in range(count - 1):
        point = []
        for p in parameters:
            if np.isfinite(p.low) and np.isfinite(p.high) and p.low > 0.0:
                point.append(float(np.exp(rng.uniform(np.log(p.low), np.log(p.high)))))
            else:
                low = max(p.low, p.start - p.scale)
                high = min(p.high, p.start + p.scale)
                point.append(float(rng.uniform(low, high)))
        points.append(np.array(point))
    return points


class _Problem:
    """One start's residual and Jacobian in scaled coordinates ``z = x / scale`` (every variable of order 1,
    so that the solver's step and termination tests weigh them alike), evaluations batched.  A step that
    would cross an upper bound is taken backwards."""

    def __init__(self, evaluate, scales, high, groups, rows):
        self.evaluate = evaluate
        self.scales = np.asarray(scales, dtype=float)
        self.high = np.asarray(high, dtype=float) / self.scales
        self.groups, self.rows = groups, rows
        self.count = 0
        self._last = None

    def residual(self, z):
        r = finite_residual(self.evaluate([z * self.scales])[0])
        self.count += 1
        self._last = (z.copy(), r)
        return r

    def jacobian(self, z):
        if self._last is None or not np.array_equal(self._last[0], z):
            self.residual(z)
        r0 = self._last[1]
        steps = np.where(z + RELATIVE_STEP > self.high, -RELATIVE_STEP, RELATIVE_STEP)
        points = []
        for group in self.groups:
            point = z.copy()
            point[group] += steps[group]
            points.append(point * self.scales)
        values = self.evaluate(points)
        self.count += len(points)
        m = r0.size
        if self.rows is None:
            return np.column_stack([(finite_residual(f) - r0) / steps[g[0]] for g, f in zip(self.groups, values)])
        columns, rows, data = [], [], []
        for group, f in zip(self.groups, values):
            diff = finite_residual(f) - r0
            for j in group:
                touched = np.arange(m) if self.rows[j] is None else self.rows[j]
                rows.append(touched)
                columns.append(np.full(touched.size, j))
                data.append(diff[touched] / steps[j])
        jacobian = scipy.sparse.csr_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(columns))),
                                           shape=(m, z.size))
        return jacobian.toarray() if m * z.size <= DENSE_LIMIT else jacobian


def _solve(evaluate, x0, scales, low, high, groups, rows, max_evaluations):
    """``(x, least_squares result in z, evaluations)`` from ``x0``."""
    problem = _Problem(evaluate, scales, high, groups, rows)
    m = problem.residual(x0 / scales).size
    solution = scipy.optimize.least_squares(problem.residual, x0 / scales, jac=problem.jacobian,
                                            bounds=(low / scales, high / scales), method='trf',
                                            tr_solver='exact' if rows is None or m * x0.size <= DENSE_LIMIT else 'lsmr',
                                            max_nfev=max_evaluations)
    return solution.x * scales, solution, problem.count


def least_squares_fit(evaluate, parameters, starts=3, seed=0, nuisance=None, max_evaluations=None, progress=None):
    """Fit ``parameters`` (:class:`Bounded`) from ``starts`` starting points; the best as a :class:`FitResult`.

    Parameters
    ----------
    evaluate : callable
        ``evaluate([x, ...]) -> [residual, ...]``, ``x = [parameter values, nuisance values]``; the
        residuals weighted so that one unit is one standard deviation of the data.
    parameters : list of Bounded
    starts : int
        The parameters' own starts and ``starts - 1`` draws (:func:`start_points`).
    nuisance : Nuisance, optional
    max_evaluations : int, optional
        Per start, of ``least_squares``'s residual function (``max_nfev``).
    progress : callable, optional
        ``progress(start index, FitResult-like dict)`` after each start.
    """
    n = len(parameters)
    low = np.array([p.low for p in parameters], dtype=float)
    high = np.array([p.high for p in parameters], dtype=float)
    scales = np.array([p.scale for p in parameters], dtype=float)
    groups, rows, k = [np.array([j]) for j in range(n)], None, 0
    if nuisance is not None:
        k = nuisance.start.size
        low, high = np.concatenate([low, np.full(k, -np.inf)]), np.concatenate([high, np.full(k, np.inf)])
        scales = np.concatenate([scales, nuisance.scale])
        groups += [n + np.asarray(g) for g in nuisance.groups]
        rows = [None] * n + list(nuisance.rows)
        held_groups = [np.asarray(g) for g in nuisance.groups]
    best, history, total = None, [], 0
    for index, point in enumerate(start_points(parameters, starts, seed)):
        x0, count = point, 0
        if k:
            # The nuisance values first, the parameters held at this start: the joint fit then starts
            # near its valley floor instead of on a wall of diverged windows.
            settled, _, count = _solve(lambda xs, point=point: evaluate([np.concatenate([point, x]) for x in xs]),
                                       nuisance.start, nuisance.scale, np.full(k, -np.inf), np.full(k, np.inf),
                                       held_groups, list(nuisance.rows), max_evaluations)
            x0 = np.concatenate([point, settled])
        x, solution, evaluations = _solve(evaluate, x0, scales, low, high, groups, rows, max_evaluations)
        total += count + evaluations
        entry = {'start': point.tolist(), 'values': x[:n].tolist(), 'cost': float(solution.cost),
                 'evaluations': count + evaluations, 'status': solution.message}
        history.append(entry)
        if progress is not None:
            progress(index, entry)
        if best is None or solution.cost < best[1].cost:
            best = (x, solution)
    x, best = best
    jacobian = best.jac.toarray() if scipy.sparse.issparse(best.jac) else np.asarray(best.jac)
    errors = (standard_errors(jacobian, best.fun) * scales)[:n]
    values = x[:n]
    size = np.maximum(np.abs(values), [abs(p.start) for p in parameters])
    size = np.where(size > 0.0, size, scales[:n])
    undetermined = ~np.isfinite(errors) | (errors >= UNDETERMINED_FRACTION * size)
    active = best.active_mask[:n]
    return FitResult(values=values, nuisance=x[n:], standard_errors=errors, undetermined=undetermined,
                     at_bound=['low' if a < 0 else 'high' if a > 0 else '' for a in active], cost=float(best.cost),
                     residual=best.fun, rms=float(np.sqrt(np.mean(best.fun ** 2))), starts=history,
                     evaluations=total)


def standard_errors(jacobian, residual, rcond=1e-10):
    """Standard errors of the linearised least-squares problem at its optimum: ``sqrt(diag(s^2 (J^T J)^+))``
    with ``s^2 = |r|^2 / (m - n)``; ``inf`` for a parameter with a component in the null space of ``J``
    (singular values below ``rcond`` times the largest, columns scaled to unit norm first)."""
    jacobian = np.asarray(jacobian, dtype=float)
    m, n = jacobian.shape
    dof = max(m - n, 1)
    s2 = float(residual @ residual) / dof
    norms = np.linalg.norm(jacobian, axis=0)
    safe = np.where(norms > 0.0, norms, 1.0)
    _, sv, vt = np.linalg.svd(jacobian / safe, full_matrices=False)
    keep = sv > rcond * (sv[0] if sv.size else 0.0)
    inverse = (vt[keep].T / sv[keep] ** 2) @ vt[keep]
    errors = np.sqrt(np.maximum(np.diag(inverse), 0.0) * s2) / safe
    null = vt[~keep]
    in_null = (norms == 0.0) | (np.abs(null).max(axis=0) > 1e-6 if null.size else np.zeros(n, dtype=bool))
    return np.where(in_null, np.inf, errors)
