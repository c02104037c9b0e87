"""Many simulations as tasks: member files, sidecars, locks, and the Dask cluster that runs them."""
# ffs.particles first: it imports ffs.batch.tasks, so a process whose first import is
# ffs.batch.tasks (a Dask worker unpickling a task) would meet it half initialised.
from ffs import particles as _particles  # noqa: F401
