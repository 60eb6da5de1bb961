"""A fit's evaluations as Dask tasks, on the cluster ``maglev sweep`` uses.

:class:`DaskEvaluator` is the ``evaluate`` of :func:`~maglev_bringup.identify.fit.least_squares_fit`:
the problem (a replay with its recording, a few megabytes) is sent to every worker once, and each
parameter vector of a batch (a Jacobian's columns) is one task.  Without a scheduler address it
starts an embedded ``LocalCluster`` of one single-threaded process per core, as a sweep does.
"""

import os

import numpy as np

from maglev_common.validation import require_module


def _evaluate(problem, x):
    """One task: ``problem.residual(x)`` (a module-level function, so that workers can unpickle it)."""
    return problem.residual(np.asarray(x, dtype=float))


class DaskEvaluator:
    """``evaluator([x, ...]) -> [problem.residual(x), ...]`` as Dask tasks.

    Parameters
    ----------
    problem : object
        Picklable, with ``residual(x) -> (m,) array``.
    scheduler : str, optional
        ``tcp://host:port`` of a running scheduler (``maglev sweep --scheduler``).
    workers : int, optional
        Processes of the embedded cluster (default: the machine's cores).
    """

    def __init__(self, problem, scheduler=None, workers=None):
        distributed = require_module('dask.distributed', '--scheduler', 'distributed')
        self.cluster = None
        if scheduler:
            self.client = distributed.Client(scheduler)
        else:
            self.cluster = distributed.LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                                    processes=True, dashboard_address=None)
            self.client = distributed.Client(self.cluster)
        self.scheduler = scheduler or 'embedded LocalCluster'
        self.tasks = 0
        self.use(problem)

    def use(self, problem):
        """Evaluate ``problem`` from now on (sent to every worker once)."""
        self._problem = self.client.scatter(problem, broadcast=True)

    @property
    def workers(self):
        """Workers of the cluster now."""
        return len(self.client.scheduler_info().get('workers', {}))

    def __call__(self, points):
        futures = [self.client.submit(_evaluate, self._problem, np.asarray(x, dtype=float), pure=False)
                   for x in points]
        self.tasks += len(futures)
        return self.client.gather(futures)

    def close(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
