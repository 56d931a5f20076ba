"""Files written whole or not at all: the Python side of host_tools/common/output_file.hpp and run_files.hpp,
for rlg-sweep and rlg_plots.py.

write_whole(target, write) fills a temporary file .NAME.tmp-XXXXXXXX beside the target, locked (flock) while its
writer lives, flushes it to disk and renames it over the target (then syncs the folder); a failure removes it and
leaves an existing target as it was. A temporary file that a killed run left holds no lock: the first write into a
folder names each one on stderr, as the C++ programs do, and leaves it alone (it holds what the killed run wrote,
never an output). check_run_files() refuses outputs that are the same file as an input or as each other.
"""
import fcntl
import os
import re
import tempfile
import time
from pathlib import Path

from standard_streams import message

_TEMPORARY = re.compile(r"^\.(.+)\.tmp-[A-Za-z0-9_]{6,8}$")
_reported = set()


class UsageError(Exception):
    """A refused command line or configuration (exit 2, nothing written)."""


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def leftover_temporary_files(folder):
    """The temporary files of killed runs in `folder`, each as a line that names it."""
    found = []
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError:
        return found
    for entry in entries:
        m = _TEMPORARY.match(entry.name)
        if not m:
            continue
        try:
            fd = os.open(entry.path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
        except OSError:
            continue
        try:
            st = os.fstat(fd)
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)  # a writer that is alive holds it locked
        except OSError:
            continue
        finally:
            os.close(fd)
        when = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(st.st_mtime))
        found.append(f"{entry.path}: {st.st_size} bytes, last written {when}, the unfinished {m.group(1)} of a run "
                     "that was killed (not an output: rename it to keep what it holds, or delete it)")
    return found


def _report_leftovers_once(folder, program):
    st = os.stat(folder)
    if (st.st_dev, st.st_ino) in _reported:
        return
    _reported.add((st.st_dev, st.st_ino))
    for line in leftover_temporary_files(folder):
        message(f"{program}: warning: {line}")


def prepare_folder(folder, program):
    """Make `folder`, name the leftovers in it, and make sure a file can be written there (OSError if not)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    _report_leftovers_once(folder, program)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".write-check.tmp-")
    os.close(fd)
    os.unlink(tmp)


def write_whole(target, write, program):
    """`write(path)` fills the temporary file through its name (pq.write_table, savefig, ...)."""
    target = Path(target)
    _report_leftovers_once(target.parent, program)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.tmp-")
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # held until the file is renamed or removed
        write(tmp)
        os.fsync(fd)
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes it 0600
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    finally:
        os.close(fd)
    dfd = os.open(target.parent, os.O_RDONLY)
    try:
        os.fsync(dfd)
    finally:
        os.close(dfd)
    return target


def _identity(path):
    """(device, inode, path below) of a file, or of its nearest existing folder; None for a character device."""
    try:
        st = os.stat(path)
        return None if (st.st_mode & 0o170000) == 0o020000 else (st.st_dev, st.st_ino, "")
    except FileNotFoundError:
        pass
    full = Path(os.path.normpath(os.path.abspath(path)))
    folder = full.parent
    while not folder.exists():
        folder = folder.parent
    st = os.stat(folder)
    return (st.st_dev, st.st_ino, str(full.relative_to(folder)))


def check_run_files(inputs, outputs):
    """Refuse (UsageError) an output that is the same file as an input or as another output: (role, path) pairs,
    compared by device and inode after symlinks are resolved."""
    ins = [(r, p, _identity(p)) for r, p in inputs]
    outs = [(r, p, _identity(p)) for r, p in outputs]
    for k, (role, path, ident) in enumerate(outs):
        if ident is None:
            continue
        for r, p, i in ins:
            if i == ident:
                raise UsageError(f"{role} {path} is the same file as {r} {p}: an output never replaces an input "
                                 "(nothing written)")
        for r, p, i in outs[:k]:
            if i == ident:
                raise UsageError(f"{r} {p} and {role} {path} are the same file: each output needs its own (nothing "
                                 "written)")
