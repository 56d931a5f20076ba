"""The standard streams of a Python host program: the Python side of host_tools/common/standard_streams.hpp.

guard_standard_streams() is the first call (before anything opens a file): a closed fd 0, 1 or 2 gets /dev/null,
so a file opened later cannot take its number. message() writes to stderr and drops what stderr does not take (a
full disk, a closed pipe): a message never changes the result. (Python ignores SIGPIPE already; the writes here go
straight to the descriptor, so nothing is left in a buffer for the interpreter to fail on at exit.)
write_data() is for a program's data on stdout: checked, False when it could not be written.
"""
import os


def guard_standard_streams():
    """Which of 0, 1, 2 were closed (each now /dev/null)."""
    closed = []
    for fd, mode in ((0, os.O_RDONLY), (1, os.O_WRONLY), (2, os.O_WRONLY)):
        try:
            os.fstat(fd)
        except OSError:
            got = os.open(os.devnull, mode)
            if got != fd:
                os.dup2(got, fd)
                os.close(got)
            closed.append(fd)
    return closed


def _write_all(fd, data):
    while data:
        data = data[os.write(fd, data):]


def message(text):
    """`text` and a newline to stderr, or nothing if stderr fails."""
    try:
        _write_all(2, (text + "\n").encode(errors="replace"))
    except OSError:
        pass


def write_data(text, program):
    """`text` to stdout; on failure `program` says so on stderr and it returns False."""
    try:
        _write_all(1, text.encode())
        return True
    except OSError as e:
        message(f"{program}: stdout: the output could not be written: {e.strerror}")
        return False
