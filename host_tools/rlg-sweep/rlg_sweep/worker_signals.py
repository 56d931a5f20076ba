"""Preloaded into the local cluster's worker processes (executors.py): SIGINT is rlg-sweep's to act on.

Ctrl-C and `timeout -s INT` signal the whole process group. rlg-sweep stops: it keeps the rows that finished, then
closes the cluster (interrupt.py). Its workers ignore the signal, and so do the rlg-point processes they start,
instead of each dying of KeyboardInterrupt with a traceback on the sweep's stderr while it stops.
"""
import signal

signal.signal(signal.SIGINT, signal.SIG_IGN)
