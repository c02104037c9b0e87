"""Many simulations as tasks: member files, sidecars, locks, and the Dask cluster that runs them."""
