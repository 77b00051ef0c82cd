// Files that are replaced whole or not at all, and survive a crash once written.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <string_view>

#include "evo/status.hpp"

namespace evo {

// Replaces `path` with `bytes` atomically and durably: a temporary file in the same
// directory is written, fsynced and renamed over `path`, then the directory is fsynced.
// Readers see the old file or the whole new one, never a part; on failure the temporary
// file is removed and `path` is left as it was.
Status write_file_atomically(const std::string& path, std::string_view bytes);

// Writes all of `bytes` to the open file `fd`, carrying on after short writes; an error names `path`,
// what was left to write and why write() stopped.
Status write_all(int fd, std::string_view bytes, const std::string& path);

// The whole contents of `path`, a regular file of at most `max_bytes`: a FIFO, device or directory
// and a longer file are refused (INVALID_ARGUMENT) before anything is read from them.
Expected<std::string> read_file(const std::string& path,
                                std::size_t max_bytes = std::numeric_limits<std::size_t>::max());

}  // namespace evo
