"""The progress bar of runs and sweeps (tqdm on stderr)."""
import sys

#: Seconds before the default progress bar first shows (short runs show none).
PROGRESS_DELAY = 2.0
#: Seconds between the lines of a bar asked for when stderr is not a terminal (a batch log).
LOG_INTERVAL = 60.0


class _Lines:
    """A stream for tqdm that writes each refresh of the bar as a line of its own, as a log
    wants it, instead of redrawing one line with carriage returns."""

    def __init__(self, stream):
        self.stream = stream

    def write(self, text):
        text = text.replace("\r", "").strip()     # a clear of the bar writes only blanks
        if text:
            self.stream.write(text + "\n")

    def flush(self):
        self.stream.flush()


def progress_bar(total, progress, desc, unit="step", initial=0):
    """tqdm bar on stderr: by default (progress=None) only on a terminal and only once the run
    has lasted PROGRESS_DELAY seconds; progress=True shows it at once, False never. Asked for
    when stderr is not a terminal, it writes a line at the start, every LOG_INTERVAL seconds
    and at the end. A unit with a leading space (" particle-steps") is counted with SI
    prefixes (1.2M particle-steps/s); ``initial`` is what was done before (a run going on
    from a checkpoint)."""
    terminal = sys.stderr.isatty()
    enabled = terminal if progress is None else bool(progress)
    if not enabled:
        return None
    from tqdm import tqdm

    common = dict(total=total, desc=desc, unit=unit, unit_scale=unit.startswith(" "), initial=initial)
    if terminal:
        return tqdm(**common, leave=False, dynamic_ncols=True, delay=PROGRESS_DELAY if progress is None else 0.0)
    return tqdm(**common, file=_Lines(sys.stderr), leave=True, ncols=100, ascii=True, mininterval=LOG_INTERVAL)
