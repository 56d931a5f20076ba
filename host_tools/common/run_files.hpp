// The files of one run told apart by what they are, not by how they are
// named: an output that is the same file as an input (c/capture.bin given as
// -o, through a symlink or a hard link, or as the data file a sidecar names)
// would replace it when it is put in place, and two outputs that are one file
// would keep only the last. Both are refused before anything is written.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace rlg::host {

struct RunFile {
  std::string role;             ///< an option ("--out"), or what it is ("the data of --capture c.json")
  std::filesystem::path path;   ///< "/dev/stdin", "/dev/stdout" for the standard streams
};

/// Throws UsageError (command_line.hpp) for an output named "-" (an output
/// is a file put in place whole; /dev/stdout writes one as it comes), and
/// for an output that is the same file as an input or as another output:
/// the same device and inode once symlinks are resolved, or for one that does
/// not exist yet the same name in the same existing folder. Character devices
/// (/dev/null) are left out: writing to one replaces nothing.
void check_run_files(const std::vector<RunFile>& inputs, const std::vector<RunFile>& outputs);

}  // namespace rlg::host
