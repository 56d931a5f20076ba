"""rlg-sweep's package. Its output files, messages and signals are those of every Python host piece: the modules of
host_tools/python (output_file, standard_streams, interrupt), put on the path here."""
import os
import sys

_SHARED = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__)))), "python")
if _SHARED not in sys.path:
    sys.path.insert(0, _SHARED)
