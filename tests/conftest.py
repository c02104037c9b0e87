"""With pytest-xdist workers, numba's cache is filled once, in the controller, before they start:
the workers then load the simulator's kernels instead of each compiling them."""


def pytest_configure(config):
    if getattr(config.option, "numprocesses", None) and not hasattr(config, "workerinput"):
        from ffs.particles.run.cache import compile_kernels

        compile_kernels()
