#include "evo/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstring>

namespace evo {
namespace {

Status io_error(const std::string& what, const std::string& path) {
  return {StatusCode::kUnavailable, what + " " + path + ": " + std::strerror(errno)};
}

// The directory that holds `path` ("." for a bare file name).
std::string directory_of(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

// A temporary name beside `path` that no other writer, thread or process, uses.
std::string temporary_name(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  return path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter.fetch_add(1));
}

}  // namespace

Status write_all(int fd, std::string_view bytes, const std::string& path) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return io_error("cannot write " + std::to_string(bytes.size() - done) + " more bytes to", path);
    done += static_cast<std::size_t>(n);
  }
  return Status::ok();
}

Status write_file_atomically(const std::string& path, std::string_view bytes) {
  // write and flush the temporary file
  const std::string tmp = temporary_name(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return io_error("cannot create", tmp);
  Status s = write_all(fd, bytes, tmp);
  if (s.is_ok() && ::fsync(fd) != 0) s = io_error("cannot flush", tmp);
  if (::close(fd) != 0 && s.is_ok()) s = io_error("cannot close", tmp);
  if (!s.is_ok()) {
    ::unlink(tmp.c_str());
    return s;
  }

  // put it in place, then make the rename itself durable
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    s = io_error("cannot rename " + tmp + " to", path);
    ::unlink(tmp.c_str());
    return s;
  }
  const std::string dir = directory_of(path);
  const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd < 0) return io_error("cannot open the directory", dir);
  if (::fsync(dir_fd) != 0) s = io_error("cannot flush the directory", dir);
  ::close(dir_fd);
  return s;
}

Expected<std::string> read_file(const std::string& path, std::size_t max_bytes) {
  // O_NONBLOCK so that opening a FIFO does not wait for a writer; a regular file ignores it
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    if (errno == ENOENT) return Status{StatusCode::kNotFound, "cannot open " + path + ": " + std::strerror(errno)};
    return io_error("cannot open", path);
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const Status s = io_error("cannot stat", path);
    ::close(fd);
    return s;
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    return invalid_argument(path + " is not a regular file");
  }
  const auto too_long = [&](const std::string& size) {
    ::close(fd);
    return invalid_argument(path + " has " + size + " bytes: at most " + std::to_string(max_bytes));
  };
  if (static_cast<std::uintmax_t>(st.st_size) > max_bytes) return too_long(std::to_string(st.st_size));
  std::string text;
  text.reserve(static_cast<std::size_t>(st.st_size));
  char buffer[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const Status s = io_error("cannot read", path);
      ::close(fd);
      return s;
    }
    if (n == 0) break;
    text.append(buffer, static_cast<std::size_t>(n));
    // a file that grew while it was read
    if (text.size() > max_bytes) return too_long("more than " + std::to_string(max_bytes));
  }
  ::close(fd);
  return text;
}

}  // namespace evo
