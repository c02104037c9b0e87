"""The progress bar of runs and sweeps (tqdm on stderr)."""
import sys

#: Seconds before the default progress bar first shows (short runs show none).
PROGRESS_DELAY = 2.0


def progress_bar(total, progress, desc, unit="step", initial=0):
    """tqdm bar on stderr: by default (progress=None) only on a terminal and only once the run
    has lasted PROGRESS_DELAY seconds; progress=True shows it at once, False never. A unit
    with a leading space (" particle-steps") is counted with SI prefixes (1.2M particle-steps/s);
    ``initial`` is what was done before (a run going on from a checkpoint)."""
    enabled = sys.stderr.isatty() if progress is None else bool(progress)
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, unit_scale=unit.startswith(" "), initial=initial, leave=False,
                dynamic_ncols=True, delay=PROGRESS_DELAY if progress is None else 0.0)
