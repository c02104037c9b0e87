"""Imported by each worker of the runner's LocalCluster at its start (a Dask preload): the
worker ignores SIGINT. A Ctrl-C reaches the whole process group; the command that started the
cluster stops the runs on its workers itself, each with a last checkpoint, and closes them."""
import signal
import threading

if threading.current_thread() is threading.main_thread():
    signal.signal(signal.SIGINT, signal.SIG_IGN)
