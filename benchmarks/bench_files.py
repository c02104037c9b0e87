"""Writing a result's groups: netCDF4 (the library that writes ffs's files) against h5netcdf
over h5py (the library that reads and checksums them).

Run:  python benchmarks/bench_files.py [--repeat 10]

The profiles and histograms of one small result are written by xarray's ``to_netcdf`` with
each engine, alternating, and the medians and their ratio printed: the measurement behind
writing the files with netCDF4 while h5py reads them (docs/architecture.md).
"""
import argparse
import os
import statistics
import tempfile
import time

from ffs import particles


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=10)
    a = ap.parse_args(argv)
    cfg = particles.SimulationConfig(n=30, diameter=1.0, tau_v=2.0, D={"xx": 1e-2, "yy": 1e-2, "zz": 1e-2},
                                     lx=15.0, ly=15.0, lz=15.0, dt=0.2, warmup=2.0, sample=4.0)
    res = particles.simulate(cfg, progress=False)
    groups = {None: res.profiles, "histograms": res.histograms}
    folder = tempfile.mkdtemp(prefix="ffs-bench-files-")
    times = {"netcdf4": [], "h5netcdf": []}
    for i in range(a.repeat + 1):                  # the first round imports the libraries
        for engine in times:
            path = os.path.join(folder, f"{engine}{i}.nc")
            t = time.perf_counter()
            for k, (group, ds) in enumerate(groups.items()):
                ds.to_netcdf(path, mode="a" if k else "w", engine=engine, group=group)
            if i:
                times[engine].append(time.perf_counter() - t)
    med = {k: statistics.median(v) * 1e3 for k, v in times.items()}
    for k, v in med.items():
        print(f"{k:9s} {v:7.1f} ms per file (median of {a.repeat})")
    print(f"h5netcdf / netcdf4: {med['h5netcdf'] / med['netcdf4']:.2f}")


if __name__ == "__main__":
    main()
